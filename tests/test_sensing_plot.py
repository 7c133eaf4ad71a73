"""The figure of true against sensed signals (figures/sensing_plot.py): what it draws of ideal, realistic,
stopped and synthetic runs, its window and rows, and that bad values never raise."""
from __future__ import annotations

import functools
import warnings

import matplotlib.image as mpimg
import numpy as np
import pytest

from dftc.figures import plots
from dftc.io import scenario
from dftc.engine import sim
from dftc.io.realism import REALISTIC
from dftc.figures.sensing_plot import LEAD_S, WINDOW_S, WINDOW_START, default_window, plot_sensing
from dftc.io.trace import SIGNALS, Trace

from helpers import shortened

DURATION = 1.3              # covers the default window [1.05, 1.25] s of ...
ONSET = 1.1                 # ... a fault at 1.1 s: it starts LEAD_S before the onset
WINDOW = (ONSET - LEAD_S, ONSET - LEAD_S + WINDOW_S)
RES = REALISTIC["sensors"]["position_resolution"]


@functools.lru_cache(maxsize=None)
def run(kind: str) -> Trace:
    """paper_config_a (ideal, 1e-4 s) or realistic_config_a (the realistic preset, 1e-3 s), shortened."""
    shipped = "paper_config_a" if kind in ("ideal", "stopped") else "realistic_config_a"
    sc = shortened(scenario.shipped(shipped), DURATION, onset=ONSET)
    changes = {"ideal": {}, "realistic": {}, "torque_sensor": {"observer.level": "torque_sensor"},
               "stopped": {"simulation.duration": 0.08, "faults": [{"joint": 2, "onset": 0.03,
                                                                    "expression": "1e308*dq"}]}}[kind]
    tr = sim.simulate(sc.replace(changes) if changes else sc)
    assert tr.completed == (kind != "stopped"), tr.message
    return tr


def draw(trace, path, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = plot_sensing(trace, path, **kw)
    with open(path, "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    img = mpimg.imread(path)
    assert img.shape[1] == round(plots.WIDTH_IN * plots.DPI) and img[..., :3].std() > 0.05
    return fig


def grid(fig):
    return fig.axes[0].get_subplotspec().get_gridspec().get_geometry()


def header(fig):
    return "\n".join([fig.get_suptitle()] + [t.get_text() for t in fig.texts])


def lines(ax):
    """{label: line} of the signals (the onset lines left out); unlabelled lines by position."""
    return {ln.get_label(): ln for ln in ax.lines if ln.get_linestyle() != ":"}


def window_slice(tr, t0, t1):
    i0 = max(int(np.searchsorted(tr.t, t0, side="right")) - 1, 0)
    return slice(i0, int(np.searchsorted(tr.t, t1, side="right")))


def quantised(x):
    return RES * np.floor(x / RES + 0.5)


def test_ideal_run_draws_the_window_with_sensed_equal_true(tmp_path):
    tr = run("ideal")
    fig = draw(tr, tmp_path / "ideal.png")
    assert grid(fig) == (2, 3) and len(fig.axes) == 6
    sl = window_slice(tr, *WINDOW)
    for r in range(2):
        pos, vel, tor = fig.axes[3 * r: 3 * r + 3]
        for ax in (pos, vel, tor):
            assert ax.get_xlim() == WINDOW
        for ax, name in ((pos, "q"), (vel, "dq")):
            sensed = lines(ax)["sensed"]
            assert sensed.get_drawstyle() == "steps-post"            # every control sample is recorded
            np.testing.assert_array_equal(sensed.get_xdata(), tr.t[sl])
            np.testing.assert_array_equal(sensed.get_ydata(), tr.signals[f"{name}_sensed"][sl, r])
            np.testing.assert_array_equal(lines(ax)["true"].get_ydata(), tr.signals[name][sl, r])
            assert ax.get_title().endswith("= 0 rad" if name == "q" else "= 0 rad/s")
        assert "no torque sensor read" in [t.get_text() for t in tor.texts]
        assert set(lines(tor)) == {"command $u$", "healthy actuator's torque $u_{actuator}$"}
        np.testing.assert_array_equal(lines(tor)["command $u$"].get_ydata(), tr.u[sl, r])
    assert len([ln for ln in fig.axes[0].lines if ln.get_linestyle() == ":"]) == 1     # the onset at 1.1 s
    assert "true vs sensed signals, t = 1.05 to 1.25 s" in header(fig) and "NOT COMPLETED" not in header(fig)


def test_realistic_run_shows_the_quantised_delayed_position(tmp_path):
    """preset = "realistic": the drawn sensed position is the true one of the sample before (one
    sample of delay) rounded to the encoder's 1.745e-4 rad, so it is off by at most one sample's
    motion plus half a quantum; the title's largest difference is that of the trace over the window."""
    tr = run("realistic")
    assert tr.control_period == tr.record_period == 1e-3
    fig = draw(tr, tmp_path / "realistic.png")
    assert grid(fig) == (2, 3)
    sl = window_slice(tr, *WINDOW)
    for r in range(2):
        pos = fig.axes[3 * r]
        q, qm = lines(pos)["true"].get_ydata(), lines(pos)["sensed"].get_ydata()
        assert lines(pos)["sensed"].get_drawstyle() == "steps-post"
        assert qm.size == q.size == sl.stop - sl.start == 201
        np.testing.assert_allclose(qm / RES, np.round(qm / RES), rtol=0, atol=1e-6)
        np.testing.assert_allclose(qm[1:], quantised(q[:-1]), rtol=0, atol=1e-12)
        worst = np.max(np.abs(tr.q_sensed[sl, r] - tr.q[sl, r]))
        assert RES / 2 < worst <= np.max(np.abs(np.diff(tr.q[sl.start - 1:sl.stop, r]))) + RES / 2 + 1e-12
        assert pos.get_title().endswith(f"= {worst:.3g} rad")
        # the realistic actuator lags the command (100 Hz first order)
        tor = lines(fig.axes[3 * r + 2])
        u, ua = tor["command $u$"].get_ydata(), tor["healthy actuator's torque $u_{actuator}$"].get_ydata()
        assert np.max(np.abs(u - ua)) > 0.01 * np.max(np.abs(u))


def test_torque_sensor_run_draws_the_true_and_sensed_output_torque(tmp_path):
    tr = run("torque_sensor")
    fig = draw(tr, tmp_path / "torque.png", joints=[2], window=(1.1, 1.12))
    assert grid(fig) == (1, 3)
    sl = window_slice(tr, 1.1, 1.12)
    tor = fig.axes[2]
    assert tor.get_xlim() == (1.1, 1.12) and not tor.texts
    drawn = lines(tor)
    np.testing.assert_array_equal(drawn["true"].get_ydata(), tr.tau_s[sl, 1])
    np.testing.assert_array_equal(drawn["sensed"].get_ydata(), tr.tau_s_sensed[sl, 1])
    worst = np.max(np.abs(tr.tau_s_sensed[sl, 1] - tr.tau_s[sl, 1]))
    assert worst > REALISTIC["sensors"]["torque_resolution"] / 2
    assert tor.get_title() == f"joint 2 torque: max $|\\Delta \\tau_s|$ = {worst:.3g} N m"


def test_a_run_stopped_by_a_divergent_fault_plots_up_to_its_last_sample(tmp_path):
    tr = run("stopped")
    fig = draw(tr, tmp_path / "stopped.png")
    assert grid(fig) == (2, 3)
    assert default_window(tr) == (0.0, float(tr.t[-1])) and tr.t[-1] < 0.08
    for ax in fig.axes:
        assert ax.get_xlim() == (0.0, float(tr.t[-1]))
    assert "NOT COMPLETED: diverged at t = " in header(fig)


def synthetic(n_samples=3000, n_joints=2, dt=1e-3, every=1, completed=True, duration=None):
    t = np.arange(n_samples) * dt * every
    sig = {k: np.zeros((n_samples, n_joints)) for k in SIGNALS}
    for i in range(n_joints):
        sig["q"][:, i] = np.sin(t + i)
        sig["q_sensed"][:, i] = np.round(sig["q"][:, i] / 0.01) * 0.01
        sig["dq"][:, i] = sig["dq_sensed"][:, i] = np.cos(t + i)
        sig["u"][:, i] = sig["u_actuator"][:, i] = 3.0 * np.sin(5 * t)
    sig["tau_s"][:] = sig["tau_s_sensed"][:] = np.nan
    return Trace(scenario="synthetic", dt=dt, control_period=dt, record_period=dt * every,
                 duration=t[-1] + dt * every if duration is None and n_samples else (duration or 1.0),
                 fault_joints=[], fault_onsets=[], t=t, signals=sig, completed=completed)


def test_non_finite_values_never_raise_and_are_counted(tmp_path):
    tr = synthetic(every=2, completed=False)
    tr.message = "diverged at t = 6 s on joint 1"
    k = np.searchsorted(tr.t, 1.1)
    tr.q_sensed[k:k + 3, 0] = [np.nan, np.inf, -1e308]
    tr.dq[k, 0] = np.inf
    tr.u[:, 1] = np.nan                                     # a signal with no number at all
    tr.tau_s[:, 0] = tr.tau_s_sensed[:, 0] = np.cos(tr.t)  # one joint reads a torque ...
    tr.tau_s[k:, 0] = 1e308                                 # ... off-scale from 1.1 s
    fig = draw(tr, tmp_path / "bad.png", window=(1.0, 1.2))
    h = header(fig)
    assert "values beyond \u00b11e+06 or not finite" in h
    assert "one control sample in 2 recorded" in h
    assert fig.axes[1].get_title().endswith("= inf rad/s")          # dq = inf against a finite sensed dq
    for ax in fig.axes:
        for ln in ax.lines:
            y = np.asarray(ln.get_ydata(), dtype=float)
            assert np.all(np.isnan(y) | (np.abs(y) <= 10.0))
        lo, hi = ax.get_ylim()
        assert np.isfinite(lo) and np.isfinite(hi)
        assert all(ln.get_drawstyle() == "default" for ln in ax.lines)    # not every sample recorded
    assert [t.get_text() for t in fig.axes[5].texts] == ["no torque sensor read"]
    assert not fig.axes[2].texts


def test_rows_joints_and_window_arguments(tmp_path):
    tr = synthetic(n_samples=300, n_joints=plots.MAX_ROWS + 2)
    fig = draw(tr, tmp_path / "many.png")
    assert grid(fig) == (plots.MAX_ROWS, 3)
    assert f"joints shown: 1-8 of {plots.MAX_ROWS + 2}" in header(fig)
    fig = draw(tr, tmp_path / "one.png", joints=[10])
    assert grid(fig) == (1, 3) and fig.axes[0].get_title().startswith("joint 10 position")
    for bad in ([0], [11], [2, 2], [], [1.0], [True]):
        with pytest.raises(ValueError, match="^joints: "):
            plot_sensing(tr, tmp_path / "x.png", joints=bad)
    for bad in ((1.0, 1.0), (2.0, 1.0), (np.nan, 1.0), (0.0, np.inf), "ab", (1.0,), 3.0):
        with pytest.raises(ValueError, match="^window: "):
            plot_sensing(tr, tmp_path / "x.png", window=bad)
    assert not (tmp_path / "x.png").exists()


def test_default_window():
    assert default_window(synthetic(n_samples=2000)) == (WINDOW_START, WINDOW_START + WINDOW_S)   # no fault
    faulty = synthetic(n_samples=3000)
    faulty.fault_joints, faulty.fault_onsets = [2, 1], [2.5, 1.5]
    assert default_window(faulty) == pytest.approx((1.45, 1.65))       # around the first onset, 1.5 s
    faulty.fault_onsets = [2.95, 2.96]                                  # near the end: moved inside the samples
    t0, t1 = default_window(faulty)
    assert t0 < 2.95 < t1 == 2.999 and t1 - t0 == pytest.approx(WINDOW_S)
    faulty.fault_onsets = [0.01, 2.0]
    assert default_window(faulty) == pytest.approx((0.0, WINDOW_S))
    short = synthetic(n_samples=500)                       # 0.5 s: its last 0.2 s
    assert default_window(short) == pytest.approx((0.499 - WINDOW_S, 0.499))
    tiny = synthetic(n_samples=50)                         # 0.05 s: all of it
    assert default_window(tiny) == (0.0, pytest.approx(0.049))
    stopped = synthetic(n_samples=5000, completed=False)   # stopped at 5 s: the last 0.2 s before it
    assert default_window(stopped) == pytest.approx((4.999 - WINDOW_S, 4.999))
    one = synthetic(n_samples=1)
    assert default_window(one) == (0.0, 1e-3)


def test_traces_without_samples_plot(tmp_path):
    empty = synthetic(n_samples=0, completed=False, duration=1.0)
    fig = draw(empty, tmp_path / "empty.png")
    assert grid(fig) == (2, 3)
    assert "no samples in the window" in [t.get_text() for t in fig.axes[0].texts]
    bare = Trace(scenario="bare", dt=1e-4, control_period=1e-4, record_period=1e-4, duration=1.0,
                 fault_joints=[], fault_onsets=[], t=np.empty(0), signals={}, completed=False)
    assert grid(draw(bare, tmp_path / "bare.png")) == (1, 3)


def test_the_window_holds_the_onset_and_no_label_runs_into_another_plot(tmp_path):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    tr = sim.simulate(shortened(scenario.shipped("realistic_config_a"), 2.0, onset=1.0))
    fig = draw(tr, tmp_path / "around.png")
    t0, t1 = fig.axes[0].get_xlim()
    assert (t0, t1) == pytest.approx((1.0 - LEAD_S, 1.0 - LEAD_S + WINDOW_S))
    r = FigureCanvasAgg(fig).get_renderer()
    tight = [ax.get_tightbbox(r) for ax in fig.axes]
    plot = [ax.get_window_extent(r) for ax in fig.axes]
    for i, b in enumerate(tight):
        assert 0.0 <= b.x0 and b.x1 <= fig.bbox.width
        for k, p in enumerate(plot):            # no tick or y label over a neighbour's plot area
            if k != i:
                assert not (b.x0 < p.x1 - 1 and p.x0 + 1 < b.x1 and b.y0 < p.y1 - 1 and p.y0 + 1 < b.y1), (i, k)
