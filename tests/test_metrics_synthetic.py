"""Every metric (dftc.analysis.metrics, and compare's per-run quantities) on hand-built Traces whose answer
is known in closed form. The time axis is dyadic (record period 2^-7 s), so 1 s, the onsets and
onset + 1 s are sample times exactly and every window edge is a sample."""
from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

from dftc.studies import compare
from dftc.analysis import metrics
from dftc.io.trace import SIGNALS, Trace

RP = 2.0 ** -7          # record period [s]; 128 samples per second
PER_S = 128


def axis(duration: float) -> np.ndarray:
    return np.arange(int(round(duration * PER_S)) + 1) * RP


def make_trace(t: np.ndarray, n: int, faults=(), **signals) -> Trace:
    """A Trace with every signal zero except ``signals`` (each (N, n)); ``faults``: (joint, onset)."""
    sig = {name: np.zeros((t.size, n)) for name in SIGNALS}
    for name, x in signals.items():
        sig[name] = np.asarray(x, dtype=float).reshape(t.size, n)
    return Trace(scenario="synthetic", dt=RP, control_period=RP, record_period=RP, duration=float(t[-1]),
                 fault_joints=[j for j, _ in faults], fault_onsets=[o for _, o in faults], t=t, signals=sig)


def rms_of_indices(a: int, b: int) -> float:
    """RMS of the integers a..b (both included): sqrt(sum k^2 / count), by the sum-of-squares formula."""
    s = lambda m: m * (m + 1) * (2 * m + 1) // 6  # noqa: E731
    return math.sqrt((s(b) - s(a - 1)) / (b - a + 1))


def index_errors(t: np.ndarray, n: int, offset: float = 0.0) -> np.ndarray:
    """q_d - q = k (the sample index) on every joint, k + offset negated on none: (N, n)."""
    k = np.arange(t.size, dtype=float)
    return np.repeat(k[:, None], n, axis=1) + offset


# ----------------------------------------------------------------------------- windows, one fault

K1, K_ONSET, K_POST, K_END = 128, 256, 384, 512      # samples at 1 s, onset 2 s, onset + 1 s, end 4 s


@pytest.fixture()
def one_fault():
    """Joint 1 faulty from 2 s, joint 2 healthy; e_1 = k, e_2 = 1000 - k."""
    t = axis(4.0)
    k = np.arange(t.size, dtype=float)
    e = np.stack([k, 1000.0 - k], axis=1)
    return make_trace(t, 2, faults=[(1, 2.0)], q_d=e)


def test_sample_times_are_exact():
    t = axis(4.0)
    assert (t[K1], t[K_ONSET], t[K_POST], t[K_END]) == (1.0, 2.0, 3.0, 4.0)


def test_pre_and_post_windows_include_and_exclude_their_edge_samples(one_fault):
    m = metrics.joint_metrics(one_fault)
    # pre = [1 s, 2 s): k = 128 .. 255; post = [3 s, end]: k = 384 .. 512
    assert m[0]["tracking_rmse_pre"] == pytest.approx(rms_of_indices(K1, K_ONSET - 1), rel=1e-12)
    assert m[0]["tracking_rmse_post"] == pytest.approx(rms_of_indices(K_POST, K_END), rel=1e-12)
    assert m[0]["tracking_max_post"] == K_END
    assert m[1]["tracking_max_post"] == 1000 - K_POST           # the post window's first sample
    # with one fault the healthy joint has the same windows
    w = metrics.trace_windows(one_fault)
    assert (w[1].pre_start, w[1].pre_end, w[1].post_start) == (1.0, 2.0, 3.0)
    assert (w[0].transient_start, w[0].transient_end) == (w[1].transient_start, w[1].transient_end) == (2.0, 3.0)


def test_transient_window_is_closed_at_both_ends(one_fault):
    # joint 1's error grows: its max is at onset + 1 s; joint 2's falls: its max is at the onset
    assert compare.transient(one_fault) == [float(K_POST), 1000.0 - K_ONSET]


def test_run_without_faults_has_pre_and_post_from_1_s_to_the_end():
    t = axis(4.0)
    tr = make_trace(t, 1, q=-index_errors(t, 1))
    m = metrics.joint_metrics(tr)[0]
    assert m["tracking_rmse_pre"] == m["tracking_rmse_post"] == pytest.approx(rms_of_indices(K1, K_END), rel=1e-12)
    assert m["faulty"] is False and m["fault_onset"] is None and m["fault_settling_time"] is None
    assert compare.transient(tr) == [None]
    assert metrics.run_metrics(tr)["windows"] == [{"joint": 1, "pre": [1.0, None], "post": [1.0, None],
                                                   "transient": None}]


# ----------------------------------------------------------------------------- windows, several onsets

def test_each_faulty_joint_is_judged_at_its_own_onset():
    """Joint 1 faulty from 2 s (and again from 3.5 s), joint 3 from 3 s, joint 2 healthy."""
    t = axis(6.0)
    tr = make_trace(t, 3, faults=[(3, 3.0), (1, 2.0), (1, 3.5)], q_d=index_errors(t, 3))
    m = metrics.joint_metrics(tr)
    end = 6 * PER_S
    # pre: the arm's healthy stretch [1 s, 2 s) for every joint
    for j in m:
        assert j["tracking_rmse_pre"] == pytest.approx(rms_of_indices(K1, K_ONSET - 1), rel=1e-12)
    assert [j["fault_onset"] for j in m] == [2.0, None, 3.0]
    # joint 1: post from 3 s; joint 3: from 4 s; healthy joint 2: from the last onset (3.5 s) + 1 s
    assert m[0]["tracking_rmse_post"] == pytest.approx(rms_of_indices(3 * PER_S, end), rel=1e-12)
    assert m[2]["tracking_rmse_post"] == pytest.approx(rms_of_indices(4 * PER_S, end), rel=1e-12)
    assert m[1]["tracking_rmse_post"] == pytest.approx(rms_of_indices(int(4.5 * PER_S), end), rel=1e-12)
    # transient: joint 1 [2, 3] s, joint 3 [3, 4] s, joint 2 [2, 4.5] s; e = k grows, so each max is its end
    assert compare.transient(tr) == [3.0 * PER_S, 4.5 * PER_S, 4.0 * PER_S]
    e_down = 2000.0 - index_errors(t, 3)
    tr_down = make_trace(t, 3, faults=[(3, 3.0), (1, 2.0), (1, 3.5)], q_d=e_down)
    assert compare.transient(tr_down) == [2000.0 - 2 * PER_S, 2000.0 - 2 * PER_S, 2000.0 - 3 * PER_S]
    assert metrics.run_metrics(tr)["windows"] == [
        {"joint": 1, "pre": [1.0, 2.0], "post": [3.0, None], "transient": [2.0, 3.0]},
        {"joint": 2, "pre": [1.0, 2.0], "post": [4.5, None], "transient": [2.0, 4.5]},
        {"joint": 3, "pre": [1.0, 2.0], "post": [4.0, None], "transient": [3.0, 4.0]}]


def test_post_pre_ratios_and_the_twin_over_the_faulty_runs_windows():
    t = axis(4.0)
    faulty = make_trace(t, 2, faults=[(2, 2.0)], q_d=index_errors(t, 2))
    twin = make_trace(t, 2, q_d=index_errors(t, 2))
    ratio = rms_of_indices(K_POST, K_END) / rms_of_indices(K1, K_ONSET - 1)
    assert compare.post_pre_ratios(faulty) == [pytest.approx(ratio, rel=1e-12)] * 2
    assert compare.post_pre_ratios(twin, windows_of=faulty) == [pytest.approx(ratio, rel=1e-12)] * 2
    assert compare.post_pre_ratios(twin) == [1.0, 1.0]          # its own windows: pre = post
    m = metrics.joint_metrics(twin, windows_of=faulty)
    assert m[1]["tracking_rmse_post"] == pytest.approx(rms_of_indices(K_POST, K_END), rel=1e-12)
    assert m[1]["faulty"] is False and m[1]["fault_onset"] is None   # the twin's own faults: none


# ----------------------------------------------------------------------------- fault estimate

def test_fault_estimate_rmse_and_nrmse_over_the_post_window():
    t = axis(4.0)
    f = np.where(t >= 2.0, 2.0, 0.0)
    err = np.where(t >= 3.0, 0.1, np.where(t >= 2.0, 5.0, 0.0))      # large in the transient only
    f_a = np.stack([f, np.zeros_like(t)], axis=1)
    f_hat = np.stack([f + err, np.full_like(t, -0.3)], axis=1)
    m = metrics.joint_metrics(make_trace(t, 2, faults=[(1, 2.0)], f_a=f_a, f_a_hat=f_hat))
    assert m[0]["fault_estimate_rmse"] == pytest.approx(0.1, rel=1e-12)
    assert m[0]["fault_estimate_nrmse"] == pytest.approx(0.05, rel=1e-12)
    assert m[1]["fault_estimate_rmse"] == pytest.approx(0.3, rel=1e-12)     # a healthy joint's false estimate
    assert m[1]["fault_estimate_nrmse"] is None
    # a fault that is zero over the post window has no NRMSE
    m = metrics.joint_metrics(make_trace(t, 1, faults=[(1, 2.0)], f_a_hat=np.full_like(t, 0.2)))
    assert m[0]["fault_estimate_rmse"] == pytest.approx(0.2, rel=1e-12) and m[0]["fault_estimate_nrmse"] is None


def settle(err, f=None, onset=2.0, duration=4.0):
    t = axis(duration)
    f = np.where(t >= onset, 1.0, 0.0) if f is None else f
    return metrics.settling_time(t, np.asarray(err, dtype=float), f, onset)


def test_settling_time_counts_an_error_at_the_tolerance_as_settled():
    t = axis(4.0)
    err = np.zeros(t.size)
    err[K_ONSET:301] = 0.5
    tol = 0.05 * 1.0
    err[301] = tol                                   # exactly 5 % of max|f|: within
    err[302:] = 0.01
    assert settle(err) == t[301] - 2.0 == 45 * RP
    err[301] = np.nextafter(tol, np.inf)             # one ulp above: outside
    assert settle(err) == t[302] - 2.0


def test_settling_time_edges():
    t = axis(4.0)
    n = t.size
    err = np.full(n, 0.5)
    assert settle(err) is None                                  # never within
    err[-1] = 0.0
    assert settle(err) == t[-1] - 2.0 == 2.0                    # within at the last sample only
    err = np.zeros(n)
    err[-1] = 0.5
    assert settle(err) is None                                  # leaves the band at the end
    err = np.zeros(n)
    err[10] = 0.5                                               # outside before the onset: does not count
    assert settle(err) == 0.0
    assert settle(np.zeros(n), onset=2.0 + RP / 2) == RP / 2    # from the first sample after the onset
    err = np.zeros(n)
    err[400] = np.nan                                           # a NaN error is outside
    assert settle(err) == t[401] - 2.0
    assert settle(np.zeros(n), onset=4.0 + RP) is None          # no sample after the onset


def test_settling_tolerance_is_5_percent_of_the_peak_after_the_onset():
    t = axis(4.0)
    f = np.where(t >= 2.0, 1.0, 0.0)
    f[K_ONSET] = 2.0                                 # the peak is the onset sample: tol = 0.1
    f[10] = 100.0                                    # before the onset: not part of the peak
    assert settle(np.full(t.size, 0.09), f=f) == 0.0
    assert settle(np.full(t.size, 0.11), f=f) is None
    f[-1] = np.inf
    assert settle(np.zeros(t.size), f=f) is None     # a non-finite fault: no tolerance


def test_joint_metrics_settling_uses_the_joints_own_onset():
    t = axis(6.0)
    f = np.zeros((t.size, 2))
    f[t >= 4.0, 1] = 1.0
    err = np.zeros((t.size, 2))
    err[(t >= 4.0) & (t < 4.5), 1] = 1.0
    err[(t >= 2.0) & (t < 2.25), 0] = 1.0
    f[t >= 2.0, 0] = 1.0
    m = metrics.joint_metrics(make_trace(t, 2, faults=[(1, 2.0), (2, 4.0)], f_a=f, f_a_hat=f + err))
    assert m[0]["fault_settling_time"] == 0.25
    assert m[1]["fault_settling_time"] == 0.5


# ----------------------------------------------------------------------------- whole-run signals

def test_coupling_rms_torque_rms_and_torque_tv():
    t = axis(4.0)                       # 513 samples, 8 whole periods of a 2 Hz sine
    amp, freq = 1.5, 2.0
    sine = amp * np.sin(2 * np.pi * freq * t)
    u = np.where(t < 2.0, 3.0, -4.0)
    tr = make_trace(t, 2, faults=[(1, 2.0)], coupling=np.stack([sine, 2 * sine], axis=1),
                    u=np.stack([sine, u], axis=1))
    m = metrics.joint_metrics(tr)
    # over the whole run: sum of sin^2 over 512 samples of whole periods is 256 (the 513th is zero)
    assert m[0]["coupling_rms"] == pytest.approx(amp * math.sqrt(256 / 513), rel=1e-12)
    assert m[1]["coupling_rms"] == pytest.approx(2 * amp * math.sqrt(256 / 513), rel=1e-12)
    assert m[1]["torque_rms"] == pytest.approx(math.sqrt((256 * 9 + 257 * 16) / 513), rel=1e-12)
    # the extremes of the sine are samples, so its total variation is 4 A per period: 4 A f per second
    assert m[0]["torque_tv"] == pytest.approx(4 * amp * freq, rel=1e-12)
    assert m[1]["torque_tv"] == pytest.approx(7.0 / 4.0, rel=1e-12)     # one step of 7 N m in 4 s


def test_torque_tv_needs_two_samples():
    t = axis(0.0)
    m = metrics.joint_metrics(make_trace(t, 1, u=np.ones((1, 1))))[0]
    assert m["torque_tv"] is None and m["tracking_rmse_pre"] is None and m["tracking_max_post"] is None


# ----------------------------------------------------------------------------- compare's quantities

def test_explained_share_is_exact_and_scale_free():
    rng = np.random.default_rng(3)
    z = rng.normal(size=400)
    w = rng.normal(size=400)
    w -= (w @ z) / (z @ z) * z                       # orthogonal to z
    err = 2.0 * z + w
    share = (4.0 * z @ z) / (err @ err)
    assert compare.explained_share(err, z) == pytest.approx(share, rel=1e-12)
    assert compare.explained_share(1e300 * err, 1e-300 * z) == pytest.approx(share, rel=1e-12)
    assert compare.explained_share(1e300 * err, 1e300 * z) == compare.explained_share(err, z)
    assert compare.explained_share(err, np.zeros_like(z)) == 0.0
    assert compare.explained_share(np.zeros(5), np.ones(5)) is None
    bad = err.copy()
    bad[7] = np.nan
    assert compare.explained_share(bad, z) is None and compare.explained_share(err, np.where(z > 2, np.inf, z)) is None


def test_rows_of_run_on_a_synthetic_run_and_twin():
    t = axis(4.0)
    k = np.arange(t.size, dtype=float)
    e = np.stack([k, k], axis=1)
    f_a = np.zeros((t.size, 2))
    f_a[t >= 2.0, 0] = 2.0
    z = np.stack([0.1 * np.sin(k / 7.0), np.zeros_like(k)], axis=1)
    f_hat = f_a + 0.5 * z
    f_hat[t < 1.0, 0] += 0.03                         # not coupling, but before 1 s: not counted
    f_hat[:, 1] = np.where(t >= 2.0, 0.1, 0.3)        # healthy joint 2: a false estimate, larger before the onset
    run = make_trace(t, 2, faults=[(1, 2.0)], q_d=e, f_a=f_a, f_a_hat=f_hat, coupling=z)
    twin_hat = np.zeros((t.size, 2))
    twin_hat[:, 1] = 0.2                              # thresholds: the floor 0.1 and 2 x 0.2
    twin = make_trace(t, 2, q_d=e, f_a_hat=twin_hat)
    settings = {"margin": 2.0, "floor": 0.1, "arm_after": 1.0, "filter": 0.0}
    rows = compare.rows_of_run("dftc", "paper", "local", run, twin, settings)
    ratio = rms_of_indices(K_POST, K_END) / rms_of_indices(K1, K_ONSET - 1)
    for r in rows:
        assert r["tracking_max_transient"] == K_POST
        assert r["post_pre_ratio"] == pytest.approx(ratio, rel=1e-12)
        assert r["post_pre_ratio_fault_free"] == pytest.approx(ratio, rel=1e-12)   # over the run's windows
        assert r["isolated_joint"] == 1 and r["false_alarms"] == 0 and r["completed"] is True
    assert rows[0]["detection_delay"] == 0.0 and rows[1]["detection_delay"] is None
    assert rows[0]["coupling_explained"] == pytest.approx(1.0, abs=1e-12)
    assert rows[1]["coupling_explained"] == 0.0
    assert rows[0]["false_estimate_ratio"] is None
    assert rows[1]["false_estimate_ratio"] == pytest.approx(0.05, rel=1e-12)


# ----------------------------------------------------------------------------- diverged runs

def diverged_trace(value: float, n: int = 2, faults=((1, 2.0),)) -> Trace:
    """Paper-like values, with every signal of joint 2 set to ``value`` from 2.5 s on."""
    t = axis(4.0)
    k = np.arange(t.size, dtype=float)
    base = {name: np.stack([np.sin(k / (9.0 + s) + i) for i in range(n)], axis=1) for s, name in enumerate(SIGNALS)}
    base["f_a"] = np.where(t[:, None] >= 2.0, 1.0, 0.0) * np.ones((1, n))
    for name in SIGNALS:
        base[name][t >= 2.5, 1] = value
    return make_trace(t, n, faults=faults, **base)


@pytest.mark.parametrize("value", [np.inf, -np.inf, np.nan])
def test_non_finite_samples_give_none_without_warnings(value):
    tr = diverged_trace(value)
    twin = diverged_trace(0.5, faults=())
    settings = {"margin": 2.0, "floor": 0.1, "arm_after": 1.0, "filter": 0.005}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        doc = metrics.run_metrics(tr)
        json.dumps(doc, allow_nan=False)             # no NaN or inf anywhere
        j2 = doc["joints"][1]
        for key in ("tracking_rmse_post", "tracking_max_post", "fault_estimate_rmse", "coupling_rms",
                    "torque_rms", "torque_tv"):
            assert j2[key] is None, key
        assert j2["tracking_rmse_pre"] is not None          # the pre window ends before the divergence
        rows = compare.rows_of_run("dftc", "paper", "local", tr, twin, settings)
        json.dumps(rows, allow_nan=False)
        assert rows[1]["tracking_max_transient"] is None and rows[1]["coupling_explained"] is None
        assert compare.post_pre_ratios(twin, windows_of=tr)[1] is not None
        c = compare.figure_window(tr, 2, 2.0)
        assert c["e_peak"] == pytest.approx(np.max(np.abs(tr.q_d[tr.t < 2.5, 1] - tr.q[tr.t < 2.5, 1])))


def test_huge_finite_values_keep_their_size():
    t = axis(4.0)
    big = np.full((t.size, 1), 1e308)
    u = np.where(t < 2.0, 1e308, 1.5e308)[:, None]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = metrics.joint_metrics(make_trace(t, 1, q=-big, coupling=big, u=u, f_a_hat=big))[0]
        assert m["tracking_rmse_pre"] == pytest.approx(1e308, rel=1e-15)
        assert m["coupling_rms"] == pytest.approx(1e308, rel=1e-15)
        assert m["tracking_max_post"] == 1e308
        assert m["torque_tv"] == pytest.approx(0.5e308 / 4.0, rel=1e-15)
        assert m["fault_estimate_rmse"] == pytest.approx(1e308, rel=1e-15)
        # a step of 3.4e308, beyond the largest float, still has a finite variation per second
        m = metrics.joint_metrics(make_trace(t, 1, q=-big, q_d=big, u=np.where(t < 2.0, -1.7e308, 1.7e308)[:, None]))[0]
        assert m["torque_tv"] == pytest.approx(1.7e308 / 2.0, rel=1e-15)
        assert m["tracking_rmse_post"] is None          # q_d - q = 2e308 is not a float


def test_comparison_figure_of_a_diverged_run_draws_without_warnings(tmp_path):
    from dftc.figures.comparison_plot import plot_comparison
    tr = diverged_trace(1e308)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        curves = [("dftc", {j: compare.figure_window(tr, j, 2.0) for j in (1, 2)}),
                  ("pid", {1: compare.figure_window(tr, 1, 2.0)})]
        path = plot_comparison(curves, "diverged", {1: 2.0, 2: 2.0}, "local", tmp_path / "c.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000
