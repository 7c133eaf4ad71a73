"""FDI post-processing (dftc.analysis.fdi) on synthetic Traces with analytically known answers."""
from __future__ import annotations

import math

import numpy as np
import pytest

from dftc.analysis import fdi
from dftc.io.trace import SIGNALS, Trace

RP = 1e-3  # record period of the synthetic traces [s]


def make_trace(f_a_hat: np.ndarray, t: np.ndarray | None = None, fault_joints=(), fault_onsets=()) -> Trace:
    """A Trace with every signal zero except f_a_hat (N, n)."""
    f_a_hat = np.asarray(f_a_hat, dtype=float)
    n_samples, n = f_a_hat.shape
    if t is None:
        t = np.arange(n_samples) * RP
    signals = {name: np.zeros((n_samples, n)) for name in SIGNALS}
    signals["f_a_hat"] = f_a_hat
    return Trace(scenario="synthetic", dt=RP / 10, control_period=RP, record_period=RP,
                 duration=float(t[-1]) if t.size else 0.0, fault_joints=list(fault_joints),
                 fault_onsets=list(fault_onsets), t=t, signals=signals)


def time_axis(duration: float) -> np.ndarray:
    return np.arange(int(round(duration / RP)) + 1) * RP


def settings(**changes) -> dict:
    s = {"margin": 2.0, "floor": 0.1, "arm_after": 1.0, "filter": 0.005}
    s.update(changes)
    return s


def bursts(t: np.ndarray, n: int, spec: dict[int, list[tuple[float, float, float]]]) -> np.ndarray:
    """f_a_hat (N, n) with value v on joint j (1-based) for t0 <= t < t1, for each (t0, t1, v)."""
    x = np.zeros((t.size, n))
    for j, items in spec.items():
        for t0, t1, v in items:
            x[(t >= t0 - 1e-12) & (t < t1 - 1e-12), j - 1] = v
    return x


# ----------------------------------------------------------------------------- residual


def test_step_response_is_analytic():
    tau = 0.02
    t = time_axis(0.2)
    x = np.ones((t.size, 3))
    x[0] = 0.0                         # the step arrives just after t = 0
    x[:, 1] *= -2.0                    # residual is |r|, per joint
    x[:, 2] *= 0.5
    r = fdi.residual(make_trace(x, t), tau)
    expected = 1.0 - np.exp(-t / tau)
    np.testing.assert_allclose(r[:, 0], expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(r[:, 1], 2.0 * expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(r[:, 2], 0.5 * expected, rtol=0, atol=1e-9)


def test_step_response_on_non_uniform_time_axis():
    tau = 0.01
    rng = np.random.default_rng(1)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(2e-4, 3e-3, 300))])
    x = np.ones((t.size, 2))
    x[0] = 0.0
    r = fdi.residual(make_trace(x, t), tau)
    np.testing.assert_allclose(r[:, 0], 1.0 - np.exp(-t / tau), rtol=0, atol=1e-9)


def test_filter_starts_at_first_sample_and_matches_recursion():
    tau = 0.004
    rng = np.random.default_rng(0)
    x = rng.normal(size=(500, 4)) + 3.0
    tr = make_trace(x)
    alpha = 1.0 - math.exp(-RP / tau)
    ref = np.empty_like(x)
    ref[0] = x[0]
    for k in range(1, x.shape[0]):
        ref[k] = ref[k - 1] + alpha * (x[k] - ref[k - 1])
    r = fdi.residual(tr, tau)
    np.testing.assert_allclose(r, np.abs(ref), rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(r[0], np.abs(x[0]))


def test_zero_time_constant_is_unfiltered():
    x = np.array([[1.0, -2.0], [-3.0, 4.0], [0.5, 0.0]])
    np.testing.assert_array_equal(fdi.residual(make_trace(x), 0.0), np.abs(x))


# ----------------------------------------------------------------------------- thresholds


def test_threshold_margin_ignores_the_start_transient():
    t = time_axis(3.0)
    x = bursts(t, 2, {1: [(0.0, 3.1, 0.3)], 2: [(0.0, 3.1, 0.02)]})
    x[t < 0.5, 0] = 50.0               # start transient, before arm_after
    thr = fdi.thresholds(make_trace(x, t), settings(margin=3.0, filter=0.0))
    np.testing.assert_allclose(thr, [0.9, 0.1])   # 3 x 0.3; 3 x 0.02 < floor


def test_threshold_uses_the_filtered_residual():
    tau = 0.02
    t = time_axis(2.0)
    x = np.zeros((t.size, 1))
    x[1500, 0] = 1.0                   # one-sample spike at 1.5 s
    thr = fdi.thresholds(make_trace(x, t), settings(filter=tau, floor=0.01))
    np.testing.assert_allclose(thr, [2.0 * (1.0 - math.exp(-RP / tau))], rtol=1e-12)


def test_zero_fault_free_residual_gives_the_floor():
    t = time_axis(2.0)
    thr = fdi.thresholds(make_trace(np.zeros((t.size, 3)), t), settings(floor=0.25))
    np.testing.assert_array_equal(thr, [0.25, 0.25, 0.25])


def test_fault_free_trace_ending_before_arm_after_is_an_error():
    t = time_axis(0.5)
    with pytest.raises(ValueError, match=r"fdi\.arm_after") as info:
        fdi.thresholds(make_trace(np.zeros((t.size, 2)), t), settings(arm_after=1.0))
    assert "\n" not in str(info.value)


# ----------------------------------------------------------------------------- detection


def test_detection_delay_of_a_step_matches_the_analytic_crossing():
    tau, onset, height = 0.02, 2.0, 1.0
    t = time_axis(3.0)
    fault_free = make_trace(bursts(t, 2, {1: [(0.0, 3.1, 0.15)]}), t)     # residual 0.15 on joint 1
    x = bursts(t, 2, {1: [(0.0, onset, 0.15), (onset, 3.1, height)]})
    # joint 1 starts at 0.15 (fault-free level), the step adds height - 0.15 at onset
    run = make_trace(x, t, fault_joints=[1], fault_onsets=[onset])
    out = fdi.report(run, fault_free, settings(filter=tau))
    thr = out["thresholds"]
    assert thr == pytest.approx([0.3, 0.1])
    # r(t) = F - (F - 0.15) exp(-(t - onset)/tau) crosses thr at:
    crossing = -tau * math.log((height - thr[0]) / (height - 0.15))
    j1 = out["joints"][0]
    assert abs(j1["detection_delay"] - crossing) <= RP
    assert j1["first_alarm"] == pytest.approx(onset + j1["detection_delay"])
    assert out["isolated_joint"] == 1
    assert out["false_alarms"] == 0
    assert out["joints"][1] == {"joint": 2, "threshold": pytest.approx(0.1), "first_alarm": None,
                                "detection_delay": None}


@pytest.mark.parametrize("tau,thr,height", [(0.005, 0.3, 1.0), (0.02, 0.5, 2.0), (0.05, 0.9, 1.0)])
def test_detection_delay_from_zero(tau, thr, height):
    onset = 1.5
    t = time_axis(2.5)
    run = make_trace(bursts(t, 1, {1: [(onset, 2.6, height)]}), t, fault_joints=[1], fault_onsets=[onset])
    out = fdi.detect(run, np.array([thr]), settings(filter=tau))
    delay = out["joints"][0]["detection_delay"]
    assert abs(delay - (-tau * math.log(1.0 - thr / height))) <= RP
    assert out["isolated_joint"] == 1 and out["false_alarms"] == 0


def _fault_on_joint_1(t, extra: dict, onset=2.0):
    """Unfiltered residuals: a step of 1 N m on joint 1 from ``onset`` plus bursts ``extra``."""
    spec = {1: [(onset, 10.0, 1.0)]}
    for j, items in extra.items():
        spec.setdefault(j, [])
        spec[j] = spec[j] + items
    return make_trace(bursts(t, 3, spec), t, fault_joints=[1], fault_onsets=[onset])


THR = np.array([0.5, 0.5, 0.5])


def test_healthy_joint_alarm_before_onset_is_false_but_does_not_steal_isolation():
    t = time_axis(3.0)
    out = fdi.detect(_fault_on_joint_1(t, {2: [(1.5, 1.6, -0.8)]}), THR, settings(filter=0.0))
    assert out["false_alarms"] == 1
    assert out["isolated_joint"] == 1
    assert out["joints"][1]["first_alarm"] == pytest.approx(1.5)
    assert out["joints"][1]["detection_delay"] is None
    assert out["joints"][0]["detection_delay"] == pytest.approx(0.0)


def test_healthy_joint_alarming_first_after_onset_gives_wrong_isolation():
    t = time_axis(3.0)
    run = _fault_on_joint_1(t, {}, onset=2.0)
    run.signals["f_a_hat"][:, 0] = 0.0
    run.signals["f_a_hat"][t >= 2.010 - 1e-12, 0] = 1.0           # faulty joint alarms at 2.010
    run.signals["f_a_hat"][(t >= 2.003 - 1e-12) & (t < 2.2), 2] = 0.9  # healthy joint 3 at 2.003
    out = fdi.detect(run, THR, settings(filter=0.0))
    assert out["isolated_joint"] == 3
    assert out["false_alarms"] == 1
    assert out["joints"][0]["detection_delay"] == pytest.approx(0.010)


def test_healthy_joint_alarming_later_is_false_but_isolation_right():
    t = time_axis(3.0)
    out = fdi.detect(_fault_on_joint_1(t, {3: [(2.5, 2.6, 0.9)]}), THR, settings(filter=0.0))
    assert out["isolated_joint"] == 1
    assert out["false_alarms"] == 1


def test_simultaneous_alarms_isolate_the_lowest_joint():
    t = time_axis(3.0)
    run = make_trace(bursts(t, 3, {2: [(2.0, 3.1, 1.0)], 3: [(2.0, 3.1, 1.0)]}), t,
                     fault_joints=[3], fault_onsets=[2.0])
    out = fdi.detect(run, THR, settings(filter=0.0))
    assert out["isolated_joint"] == 2
    assert out["false_alarms"] == 1


def test_alarm_before_onset_on_the_faulty_joint_is_false():
    t = time_axis(3.0)
    out = fdi.detect(_fault_on_joint_1(t, {1: [(1.2, 1.3, 0.7)]}), THR, settings(filter=0.0))
    j1 = out["joints"][0]
    assert out["false_alarms"] == 1
    assert j1["first_alarm"] == pytest.approx(1.2)
    assert j1["detection_delay"] == pytest.approx(0.0)
    assert out["isolated_joint"] == 1


def test_earliest_onset_of_a_joint_with_two_faults_counts():
    t = time_axis(3.0)
    x = bursts(t, 2, {1: [(1.5, 1.6, 0.9), (2.0, 3.1, 1.0)]})
    run = make_trace(x, t, fault_joints=[1, 1], fault_onsets=[1.4, 2.0])
    out = fdi.detect(run, THR[:2], settings(filter=0.0))
    assert out["false_alarms"] == 0
    assert out["joints"][0]["detection_delay"] == pytest.approx(0.1)


def test_two_separate_bursts_are_two_false_alarms():
    t = time_axis(3.0)
    out = fdi.detect(_fault_on_joint_1(t, {2: [(1.2, 1.3, 0.9), (2.4, 2.5, 0.9)]}), THR, settings(filter=0.0))
    assert out["false_alarms"] == 2
    # one long burst is one episode
    out = fdi.detect(_fault_on_joint_1(t, {2: [(1.2, 2.5, 0.9)]}), THR, settings(filter=0.0))
    assert out["false_alarms"] == 1


def test_samples_before_arm_after_are_ignored():
    t = time_axis(3.0)
    out = fdi.detect(_fault_on_joint_1(t, {2: [(0.2, 0.9, 5.0)]}), THR, settings(filter=0.0, arm_after=1.0))
    assert out["false_alarms"] == 0
    assert out["joints"][1]["first_alarm"] is None
    # an alarm already on when counting starts is one episode, first counted at arm_after
    out = fdi.detect(_fault_on_joint_1(t, {2: [(0.2, 1.5, 5.0)]}), THR, settings(filter=0.0, arm_after=1.0))
    assert out["false_alarms"] == 1
    assert out["joints"][1]["first_alarm"] == pytest.approx(1.0)
    # the same with counting from t = 0: an alarm on at the very first sample is one episode
    out = fdi.detect(_fault_on_joint_1(t, {2: [(0.0, 1.5, 5.0)]}), THR, settings(filter=0.0, arm_after=0.0))
    assert out["false_alarms"] == 1
    assert out["joints"][1]["first_alarm"] == 0.0


def test_run_without_faults_every_episode_is_false():
    t = time_axis(3.0)
    run = make_trace(bursts(t, 2, {1: [(1.2, 1.3, 0.9)], 2: [(1.5, 1.6, 0.9), (2.0, 2.1, -0.9)]}), t)
    out = fdi.detect(run, THR[:2], settings(filter=0.0))
    assert out["false_alarms"] == 3
    assert out["isolated_joint"] is None
    assert all(j["detection_delay"] is None for j in out["joints"])


def test_missed_fault():
    tau, onset = 0.005, 2.0
    t = time_axis(3.0)
    fault_free = make_trace(np.zeros((t.size, 2)), t)
    run = make_trace(bursts(t, 2, {1: [(onset, 3.1, 0.09)]}), t, fault_joints=[1], fault_onsets=[onset])
    out = fdi.report(run, fault_free, settings(filter=tau))    # thresholds = floor 0.1 > 0.09
    assert out["thresholds"] == [0.1, 0.1]
    assert out["joints"][0]["detection_delay"] is None
    assert out["joints"][0]["first_alarm"] is None
    assert out["isolated_joint"] is None
    assert out["false_alarms"] == 0


def test_threshold_count_must_match_joints():
    t = time_axis(1.5)
    with pytest.raises(ValueError):
        fdi.detect(make_trace(np.zeros((t.size, 2)), t), np.array([0.1, 0.1, 0.1]), settings())


# ----------------------------------------------------------------------------- boundaries, on exact sample times

DRP = 2.0 ** -7        # a dyadic record period: 1 s, 2 s and every k * DRP are exact sample times


def dyadic(duration: float) -> np.ndarray:
    return np.arange(int(round(duration / DRP)) + 1) * DRP


def test_threshold_counts_the_sample_at_arm_after_and_not_the_one_before():
    t = dyadic(3.0)
    k1 = 128                                    # t = 1.0 s = arm_after
    assert t[k1] == 1.0
    x = np.full((t.size, 2), 0.2)
    x[k1, 0] = 0.7                              # the peak after arming, at its first sample
    x[k1 - 1, 1] = 9.0                          # the last sample before arming: ignored
    thr = fdi.thresholds(make_trace(x, t), settings(margin=2.5, floor=0.1, filter=0.0))
    np.testing.assert_array_equal(thr, [2.5 * 0.7, 2.5 * 0.2])
    thr = fdi.thresholds(make_trace(x, t), settings(margin=2.5, floor=0.6, filter=0.0))
    np.testing.assert_array_equal(thr, [2.5 * 0.7, 0.6])     # the floor where margin x peak is below it


def test_alarm_is_strictly_above_the_threshold():
    t = dyadic(3.0)
    thr = 0.75
    x = np.zeros((t.size, 2))
    x[t >= 2.0, 0] = thr                                        # exactly at the threshold: no alarm
    x[t >= 2.0, 1] = np.nextafter(thr, np.inf)                  # one ulp above: an alarm
    out = fdi.detect(make_trace(x, t, fault_joints=[1, 2], fault_onsets=[2.0, 2.0]), np.array([thr, thr]),
                     settings(filter=0.0))
    assert out["joints"][0]["first_alarm"] is None and out["joints"][0]["detection_delay"] is None
    assert out["joints"][1]["first_alarm"] == 2.0 and out["joints"][1]["detection_delay"] == 0.0
    assert out["isolated_joint"] == 2 and out["false_alarms"] == 0


def test_a_nan_residual_is_an_alarm():
    t = dyadic(3.0)
    x = np.zeros((t.size, 1))
    x[t >= 2.5, 0] = np.nan
    out = fdi.detect(make_trace(x, t), np.array([0.5]), settings(filter=0.005))
    assert out["joints"][0]["first_alarm"] == 2.5 and out["false_alarms"] == 1


def test_filter_matches_the_closed_form_step_response_to_rounding():
    """tau r' = x - r with x = 1 from the second sample: r(t_k) = 1 - exp(-t_k / tau) at every sample,
    for the uniform (lfilter) and the non-uniform (loop) branch."""
    tau = 0.05
    t = dyadic(1.0)
    x = np.ones((t.size, 1))
    x[0] = 0.0
    np.testing.assert_allclose(fdi.residual(make_trace(x, t), tau)[:, 0], -np.expm1(-t / tau), rtol=0, atol=2e-15)
    t2 = np.concatenate([t[:64], t[64] + 3.0 * (t[64:] - t[64])])   # the spacing triples half way
    r2 = fdi.residual(make_trace(x, t2), tau)[:, 0]
    np.testing.assert_allclose(r2, -np.expm1(-t2 / tau), rtol=0, atol=2e-15)


def test_detection_delay_is_zero_for_an_alarm_at_the_onset_sample():
    t = dyadic(3.0)
    x = np.zeros((t.size, 1))
    x[t >= 2.0, 0] = 1.0
    out = fdi.detect(make_trace(x, t, fault_joints=[1], fault_onsets=[2.0]), np.array([0.5]), settings(filter=0.0))
    assert out["joints"][0]["detection_delay"] == 0.0
    assert out["false_alarms"] == 0                              # an episode starting at the onset is not false
    x[t >= 2.0 + 5 * DRP, 0] = 1.0
    x[(t >= 2.0) & (t < 2.0 + 5 * DRP), 0] = 0.0
    out = fdi.detect(make_trace(x, t, fault_joints=[1], fault_onsets=[2.0]), np.array([0.5]), settings(filter=0.0))
    assert out["joints"][0]["detection_delay"] == 5 * DRP


def test_an_alarm_at_the_first_onset_sample_counts_for_isolation():
    t = dyadic(3.0)
    x = np.zeros((t.size, 2))
    x[t == 2.0, 1] = 1.0                                         # healthy joint 2: one sample at the onset
    x[t >= 2.0 + DRP, 0] = 1.0                                   # faulty joint 1: from the next sample
    out = fdi.detect(make_trace(x, t, fault_joints=[1], fault_onsets=[2.0]), np.array([0.5, 0.5]),
                     settings(filter=0.0))
    assert out["isolated_joint"] == 2 and out["false_alarms"] == 1
    assert out["joints"][0]["detection_delay"] == DRP


def test_each_faulty_joint_is_judged_at_its_own_onset():
    """Faults on joint 1 from 2 s and on joint 2 from 2.5 s: joint 2's alarm at 2.25 s is false, its
    delay counts from 2.5 s; isolation looks from the first onset (joint 1 alarms from 2 s + 2
    samples to 2.375 s only, so judged from 2.5 s joint 2 would be isolated)."""
    t = dyadic(3.5)
    x = np.zeros((t.size, 2))
    x[(t >= 2.25) & (t < 2.3), 1] = 1.0
    x[t >= 2.5 + 3 * DRP, 1] = 1.0
    x[(t >= 2.0 + 2 * DRP) & (t < 2.375), 0] = 1.0
    out = fdi.detect(make_trace(x, t, fault_joints=[2, 1], fault_onsets=[2.5, 2.0]), np.array([0.5, 0.5]),
                     settings(filter=0.0))
    assert out["false_alarms"] == 1
    assert out["joints"][0]["detection_delay"] == 2 * DRP
    assert out["joints"][1]["detection_delay"] == 3 * DRP
    assert out["joints"][1]["first_alarm"] == 2.25
    assert out["isolated_joint"] == 1


def test_rising_edges_count_episodes_not_samples():
    t = dyadic(3.0)
    x = np.zeros((t.size, 1))
    for a in (1.25, 1.5, 1.75):
        x[(t >= a) & (t < a + 0.1), 0] = 1.0                     # three episodes of 13 samples
    x[t == 2.5, 0] = 1.0                                         # and one of a single sample
    out = fdi.detect(make_trace(x, t), np.array([0.5]), settings(filter=0.0))
    assert out["false_alarms"] == 4
