
import warnings
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

from dftc.figures import plots
from dftc.figures.plots import envelope, plot_run
from dftc.io.trace import SIGNALS, Trace

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def make_trace(n_samples=20_000, n_joints=2, dt=1e-4, faults=((1, 1.0),), completed=True,
               message="", duration=None):
    t = np.arange(n_samples) * dt
    alt = np.where(np.arange(n_samples) % 2 == 0, 1.0, -1.0)[:, None]
    sig = {k: np.zeros((n_samples, n_joints)) for k in SIGNALS}
    for i in range(n_joints):
        sig["q_d"][:, i] = 0.5 * np.sin(2 * np.pi * (i + 1) * t)
        sig["q"][:, i] = sig["q_d"][:, i] - 0.01 * np.exp(-t / 0.1)
    for j, onset in faults:
        sig["f_a"][:, j - 1] = np.where(t >= onset, 3.0 + np.sin(2 * np.pi * (t - onset)), 0.0)
    sig["f_a_hat"] = sig["f_a"] + 0.8 * alt
    sig["u"] = 5.0 * np.cos(2 * np.pi * t)[:, None] + sig["f_a"] + 2.0 * alt   # chattering torque
    return Trace(scenario="synthetic_2dof", dt=dt, control_period=dt, record_period=dt,
                 duration=n_samples * dt if duration is None else duration,
                 fault_joints=[j for j, _ in faults], fault_onsets=[o for _, o in faults],
                 t=t, signals=sig, completed=completed, message=message, wall_time_s=0.0,
                 steps=n_samples)


# --------------------------------------------------------------------------- envelope

def test_envelope_alternating_plus_ramp_is_exact():
    # x[i] = i + (-1)^i; bins of 10 samples: bin b spans i = 10b .. 10b+9, so
    # min = 10b (at i = 10b+1), max = 10b+9 (at i = 10b+8), mean = 10b+4.5
    n, k = 1000, 10
    i = np.arange(n)
    x = i + np.where(i % 2 == 0, 1.0, -1.0)
    t = i * 1e-3
    t_c, lo, hi, mean = envelope(t, x, max_points=n // k)
    b = np.arange(n // k)
    assert t_c.shape == lo.shape == hi.shape == mean.shape == (n // k,)
    np.testing.assert_array_equal(lo, 10.0 * b)
    np.testing.assert_array_equal(hi, 10.0 * b + 9)
    np.testing.assert_allclose(mean, 10.0 * b + 4.5, rtol=0, atol=1e-12)
    np.testing.assert_allclose(t_c, (10.0 * b + 4.5) * 1e-3, rtol=0, atol=1e-12)


def test_envelope_uneven_last_bin():
    x = np.arange(10.0)
    t_c, lo, hi, mean = envelope(x, x, max_points=3)   # bins of 4: [0..3] [4..7] [8, 9]
    np.testing.assert_array_equal(lo, [0, 4, 8])
    np.testing.assert_array_equal(hi, [3, 7, 9])
    np.testing.assert_allclose(mean, [1.5, 5.5, 8.5])
    np.testing.assert_allclose(t_c, [1.5, 5.5, 8.5])


def test_envelope_bins_are_even_so_alternation_cancels():
    # 3000 samples into <= 1000 bins would be 3 per bin; it is rounded up to 4, so the
    # bin mean of a +-1 alternation around 5 is exactly 5 while lo/hi keep the amplitude
    n = 3000
    x = 5.0 + np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    t_c, lo, hi, mean = envelope(np.arange(n) * 1e-4, x, max_points=1000)
    assert t_c.size == n // 4
    np.testing.assert_array_equal(mean, 5.0)
    np.testing.assert_array_equal(lo, 4.0)
    np.testing.assert_array_equal(hi, 6.0)


@pytest.mark.parametrize("n", [1, 7, 3999, 4000, 4001, 8001, 200_000, 200_001])
@pytest.mark.parametrize("max_points", [1, 3, 4000])
def test_envelope_never_more_than_max_points(n, max_points):
    t = np.arange(n) * 1e-4
    x = np.sin(t)
    t_c, lo, hi, mean = envelope(t, x, max_points=max_points)
    assert 1 <= t_c.size <= max_points
    assert lo.shape == hi.shape == mean.shape == t_c.shape
    assert np.all(lo <= mean + 1e-15) and np.all(mean <= hi + 1e-15)
    assert lo.min() == x.min() and hi.max() == x.max()


def test_envelope_short_signal_is_identity_and_2d():
    t = np.linspace(0, 1, 50)
    x = np.stack([np.sin(t), np.cos(t)], axis=1)
    t_c, lo, hi, mean = envelope(t, x, max_points=100)
    np.testing.assert_array_equal(t_c, t)
    for a in (lo, hi, mean):
        np.testing.assert_array_equal(a, x)


def test_envelope_ignores_non_finite_and_handles_empty():
    x = np.array([1.0, np.nan, 3.0, np.inf, np.nan, np.nan])
    _, lo, hi, mean = envelope(np.arange(6.0), x, max_points=3)
    np.testing.assert_array_equal(lo[:2], [1.0, 3.0])
    np.testing.assert_array_equal(hi[:2], [1.0, 3.0])
    np.testing.assert_array_equal(mean[:2], [1.0, 3.0])
    assert np.isnan(lo[2]) and np.isnan(hi[2]) and np.isnan(mean[2])
    t_c, lo, hi, mean = envelope(np.empty(0), np.empty(0))
    assert t_c.size == lo.size == hi.size == mean.size == 0


def test_minmax_line_keeps_extremes_in_time_order():
    n = 20_000
    t = np.arange(n) * 1e-4
    x = np.sin(2 * np.pi * t) + np.where(np.arange(n) % 2 == 0, 0.1, -0.1)
    tt, xx = plots._minmax_line(t, x, max_points=1000)
    assert tt.size <= 2 * 1000
    assert np.all(np.diff(tt) >= 0)
    assert xx.max() == x.max() and xx.min() == x.min()


def test_bin_label_from_data():
    assert plots._bin_label(make_trace(n_samples=200_000)) == "5 ms"
    # 20,000 samples into <= 4000 bins: 5 per bin, rounded up to 6
    assert plots._bin_label(make_trace(n_samples=20_000)) == "600 \u00b5s"
    # a 1 kHz record whose sample spacing rounds to just under 1 ms: "1 ms", not "1e+03 µs"
    just_under = 0.0009999999999998899
    assert just_under < 1e-3 and plots._fmt_duration(just_under) == "1 ms"
    assert plots._fmt_duration(0.0005) == "500 \u00b5s" and plots._fmt_duration(2.0) == "2 s"


def test_a_record_of_one_sample_per_bin_draws_lines_without_a_band(tmp_path, monkeypatch):
    """2 s at 1 kHz: 2000 samples, each its own bin: no band equal to its line, and no bin duration."""
    from matplotlib.collections import PolyCollection
    from matplotlib.figure import Figure
    legends = []
    save = Figure.savefig

    def spy(fig, path, *args, **kwargs):
        legends.append(([t.get_text() for t in fig.legends[0].get_texts()],
                        sum(isinstance(c, PolyCollection) for ax in fig.axes for c in ax.collections)))
        save(fig, path, *args, **kwargs)
    monkeypatch.setattr(Figure, "savefig", spy)
    plot_run(make_trace(n_samples=2000, dt=1e-3), tmp_path)
    (fault, bands_f), _, (errors, bands_e) = legends
    assert fault == ["actual fault", "estimate (every sample)", "fault onset"] and bands_f == 0
    assert errors == ["error (every sample)", "torque (every sample)", "fault onset"] and bands_e == 0
    legends.clear()
    plot_run(make_trace(n_samples=20_000, dt=1e-3), tmp_path)       # 6 samples a bin: band and mean
    assert legends[0][0][:3] == ["estimate (min\u2013max per 6 ms)", "actual fault", "estimate, 6 ms mean"]
    assert legends[0][1] == 1


@pytest.mark.parametrize("scale", [1.0, 1e3, 1e-3])
def test_y_labels_stay_inside_the_figure(scale, tmp_path, monkeypatch):
    """Wide tick labels ('-2000') once the header is laid out: every axes' labels within the canvas."""
    from matplotlib.figure import Figure
    boxes = []
    save = Figure.savefig

    def spy(fig, path, *args, **kwargs):
        r = fig.canvas.get_renderer()
        boxes.extend((ax.yaxis.label.get_window_extent(r), ax.get_tightbbox(r), fig.bbox.width) for ax in fig.axes)
        save(fig, path, *args, **kwargs)
    monkeypatch.setattr(Figure, "savefig", spy)
    tr = make_trace(n_samples=2000, dt=1e-3)
    for k in ("f_a", "f_a_hat", "u"):
        tr.signals[k][:] *= scale
    plot_run(tr, tmp_path)
    assert len(boxes) == 7
    for label, tight, width in boxes:
        assert 0.0 <= tight.x0 and tight.x1 <= width and 0.0 <= label.x0


# --------------------------------------------------------------------------- figures

def check_pngs(paths, out_dir):
    assert [p.name for p in paths] == ["fault_estimate.png", "tracking.png", "errors_torque.png"]
    for p in paths:
        assert p.parent == out_dir and p.is_file() and p.stat().st_size > 10_000
        with open(p, "rb") as fh:
            assert fh.read(8) == PNG_SIGNATURE
        img = mpimg.imread(p)
        h, w = img.shape[:2]
        assert w == round(plots.WIDTH_IN * plots.DPI)       # 10 in at 110 dpi
        assert 300 <= h <= 2500 and img.shape[2] in (3, 4)
        assert img[..., :3].std() > 0.05                    # not a blank canvas


def test_plot_run_writes_three_pngs(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt
    before = len(plt.get_fignums())
    tr = make_trace()
    out = tmp_path / "figs"
    seen = spy_figures(monkeypatch)
    paths = plot_run(tr, out)
    assert [s["axes"] for s in seen] == [1, 2, 4]        # a small arm: every joint, nothing left out
    for s in seen:
        assert "shown" not in s["header"] and "beyond" not in s["header"] and "marked" not in s["header"]
    check_pngs(paths, out)
    assert len(plt.get_fignums()) == before                  # every figure closed
    h_fault = mpimg.imread(paths[0]).shape[0]                # 1 faulty joint -> 1 row
    h_track = mpimg.imread(paths[1]).shape[0]                # 2 joints -> 2 rows
    assert h_track > h_fault


def test_plot_run_without_faults(tmp_path):
    tr = make_trace(faults=())
    paths = plot_run(tr, tmp_path)
    check_pngs(paths, tmp_path)
    # every joint's false estimate is shown: as many rows as the tracking figure
    assert mpimg.imread(paths[0]).shape[0] == mpimg.imread(paths[1]).shape[0]


def test_plot_run_incomplete_trace(tmp_path):
    tr = make_trace(n_samples=12_000, duration=2.0, faults=((2, 0.5), (1, 0.8)), completed=False,
                    message="diverged at t = 1.2000 s on joint 2 (|q| > 50 rad); " * 3)
    check_pngs(plot_run(tr, tmp_path), tmp_path)


def test_plot_run_empty_incomplete_trace(tmp_path):
    tr = make_trace(n_samples=0, duration=1.0, completed=False, message="no sample recorded")
    paths = plot_run(tr, tmp_path)
    for p in paths:
        with open(p, "rb") as fh:
            assert fh.read(8) == PNG_SIGNATURE


def test_plot_run_on_long_trace(tmp_path):
    tr = make_trace(n_samples=200_000, n_joints=4, faults=((1, 8.0), (3, 12.0)))
    check_pngs(plot_run(tr, tmp_path), tmp_path)


# --------------------------------------------------------------------------- bounded, whatever the trace holds

def spy_figures(monkeypatch, write=True):
    """What each saved figure holds, read just before it is written (or instead, without
    ``write``): its grid, per axes the onset lines' times, every line's y data and the y limits,
    and the header texts."""
    from matplotlib.figure import Figure
    seen = []
    save = Figure.savefig

    def spy(fig, path, *args, **kwargs):
        axes = fig.axes
        seen.append({
            "name": Path(path).name,
            "axes": len(axes),
            "onsets": [[ln.get_xdata()[0] for ln in ax.lines if ln.get_linestyle() == ":"] for ax in axes],
            "ydata": [np.asarray(ln.get_ydata(), dtype=float) for ax in axes for ln in ax.lines
                      if ln.get_linestyle() != ":"],
            "ylim": [ax.get_ylim() for ax in axes],
            "header": "\n".join([fig.get_suptitle()] + [t.get_text() for t in fig.texts]),
        })
        if write:
            save(fig, path, *args, **kwargs)
    monkeypatch.setattr(Figure, "savefig", spy)
    return seen


def test_figures_of_many_joints_and_faults_are_bounded(tmp_path, monkeypatch):
    """64 joints and 111 fault onsets: at most MAX_ROWS rows per figure (the faulty joints first,
    by first onset), at most MAX_ONSETS onset lines per plot (its own joint's first), and the
    header says what is left out."""
    faults = ([(60, 0.201 + 0.01 * k) for k in range(100)] + [(61, 0.3)]
              + [(j, 0.5 + 0.01 * (j - 10)) for j in range(10, 20)])
    tr = make_trace(n_samples=2000, n_joints=64, dt=1e-3, faults=faults)
    seen = spy_figures(monkeypatch, write=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        plot_run(tr, tmp_path)
    assert [s["name"] for s in seen] == list(plots.FILENAMES)
    fault_fig, tracking, errors = seen
    assert (fault_fig["axes"], tracking["axes"], errors["axes"]) == (8, 8, 16)
    assert plots.MAX_ROWS == 8
    assert "faulty joints shown: 10-15, 60, 61 of 12" in fault_fig["header"]
    for fig in (tracking, errors):
        assert "joints shown: 10-15, 60, 61 of 64 (the faulty ones first" in fig["header"]
        assert "every joint is in trace.npz" in fig["header"]
        assert "at most 10 fault onsets marked per plot (111 in all)" in fig["header"]
        assert max(len(o) for o in fig["onsets"]) == plots.MAX_ONSETS
    # the row of joint 60 (7th) marks its own first ten onsets; the row of joint 10 (1st) its own
    # onset and the nine earliest others
    np.testing.assert_allclose(sorted(tracking["onsets"][6]), 0.201 + 0.01 * np.arange(10))
    np.testing.assert_allclose(sorted(tracking["onsets"][0]), [0.201, 0.211, 0.221, 0.231, 0.241, 0.251,
                                                                0.261, 0.271, 0.281, 0.5])
    np.testing.assert_allclose(sorted(fault_fig["onsets"][6]), 0.201 + 0.01 * np.arange(10))
    assert fault_fig["onsets"][7] == [0.3]


@pytest.mark.parametrize("value", [1e308, np.inf, np.nan])
def test_figures_of_huge_and_non_finite_values(value, tmp_path, monkeypatch):
    """A diverged run's last samples (1e308, inf, NaN, of both signs in one plot) draw without an
    exception or a warning, off-scale values just past the others so that they keep their scale,
    and the header counts them."""
    tr = make_trace(n_samples=2000, faults=((1, 0.05),), completed=False,
                    message="diverged at t = 0.2000 s on joint 1 (its state is not finite after a plant step)")
    for key in ("q", "u", "f_a", "f_a_hat"):
        tr.signals[key][-3:, 0] = value
    tr.signals["u"][-5, 0] = -value                  # both signs in one plot: a span past the float range
    tr.signals["u"][:, 1] = np.nan                   # a signal with no number at all
    seen = spy_figures(monkeypatch)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        paths = plot_run(tr, tmp_path)
    check_pngs(paths, tmp_path)
    for fig in seen:
        for y in fig["ydata"]:
            assert np.all(np.isnan(y) | (np.abs(y) <= 20.0))      # the synthetic signals stay within +-8
        for lo, hi in fig["ylim"]:
            assert np.isfinite(lo) and np.isfinite(hi) and hi - lo < 40.0
    fault_fig, tracking, errors = seen
    assert "6 values beyond \u00b11e+06 or not finite" in fault_fig["header"]   # f_a, f_a_hat of joint 1
    assert "3 values beyond" in tracking["header"]                             # q of joint 1
    assert "2007 values beyond" in errors["header"]   # joint 1: error 3, u 3 + 1; joint 2: u 2000


def test_display_keeps_the_scale_of_the_finite_values():
    notes = plots._Notes(make_trace(n_samples=10), [1], 1)
    y = plots._display(np.array([1.0, 3.0, np.inf, -1e308, np.nan, 2.0e6, 2.0]), notes)
    np.testing.assert_array_equal(y, [1.0, 3.0, 3.2, 0.8, np.nan, 3.2, 2.0])
    assert notes.clipped == 4
    y = plots._display(np.array([np.inf, np.nan, -np.inf]), notes)     # nothing finite to scale by
    np.testing.assert_array_equal(y, [plots.DISPLAY_LIMIT, np.nan, -plots.DISPLAY_LIMIT])
    x = np.array([-5.0, 7.0])
    assert plots._display(x, notes) is x and notes.clipped == 7


def test_empty_traces_plot_without_warnings(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for k, tr in enumerate([make_trace(n_samples=0, duration=1.0, completed=False, message="no sample"),
                                make_trace(n_samples=1, duration=1e-4)]):
            for p in plot_run(tr, tmp_path / str(k)):
                assert p.stat().st_size > 5_000
        bare = Trace(scenario="bare", dt=1e-4, control_period=1e-4, record_period=1e-4, duration=1.0,
                     fault_joints=[], fault_onsets=[], t=np.empty(0), signals={}, completed=False)
        for p in plot_run(bare, tmp_path / "bare"):
            assert p.stat().st_size > 5_000
