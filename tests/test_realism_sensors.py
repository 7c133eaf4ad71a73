"""What each module senses and what its actuator delivers (scenario [sensors], [actuators];
engine/hardware.py), checked on the recorded true and sensed signals of short runs: exact
quantisation, a delay of exactly k samples, the velocity difference and its first-order filter,
the noise streams' statistics, the torque sensor's filter, the actuator's torque loop (the exact
mean of a first-order response over each step) and f_a as the fault alone."""
from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from scipy.integrate import quad

from dftc.engine import layout as L, noise, sim
from dftc.engine import hardware as H
from dftc.io.scenario import shipped
from dftc.engine.trajectory import reference

from helpers import shortened

TS = 1e-4          # paper_config_a: dt = control_period = 1e-4 s, every sample recorded
N = 2500           # samples of a 0.25 s run


@functools.lru_cache(maxsize=None)
def base():
    """Configuration A, 0.25 s, no fault: 2500 samples (the closed-form engine: [sensors] and
    [actuators] alone keep the plant's kind)."""
    sc = shortened(shipped("paper_config_a"), 0.25)
    assert sc.simulation["dt"] == sc.simulation["control_period"] == TS and sc.simulation["record_every"] == 1
    return sc


def run(changes: dict):
    tr = sim.simulate(base().replace(changes))
    assert tr.completed, tr.message
    assert len(tr.t) == N
    return tr


def quantised(x, res):
    """Round to the nearest multiple of res (halves up), numpy's arithmetic."""
    return res * np.floor(x / res + 0.5)


def assert_on_grid(x, res):
    k = x / res
    assert np.max(np.abs(k - np.round(k))) <= 1e-9


# ----------------------------------------------------------------------------- the ideal module

def test_ideal_hardware_passes_every_signal_through_unchanged():
    for level in ("local", "torque_sensor"):
        tr = run({"observer.level": level})
        s = tr.signals
        assert np.array_equal(s["q_sensed"], s["q"]) and np.array_equal(s["dq_sensed"], s["dq"])
        assert np.array_equal(s["u_actuator"], s["u"])
        if level == "local":        # no module reads a torque sensor
            assert np.isnan(s["tau_s"]).all()
        else:
            assert np.isfinite(s["tau_s"]).all() and np.array_equal(s["tau_s_sensed"], s["tau_s"])


def test_a_torque_sensor_nobody_reads_is_recorded_as_not_measured():
    tr = run({"sensors.position_resolution": 1e-3})      # observer level local
    assert np.isnan(tr.signals["tau_s"]).all()
    assert np.isnan(tr.signals["tau_s_sensed"]).all()


# ----------------------------------------------------------------------------- quantisation

def test_the_encoder_quantises_q_exactly():
    r = 1e-3
    tr = run({"sensors.position_resolution": r})
    q, qs = tr.signals["q"], tr.signals["q_sensed"]
    assert_on_grid(qs, r)
    err = np.abs(qs - q)
    assert err.max() <= r / 2 + 1e-15
    assert err.max() > 0.45 * r                # the nearest multiple, not a finer grid
    assert np.array_equal(qs, quantised(q, r))
    assert np.array_equal(tr.signals["dq_sensed"], tr.signals["dq"])      # measured velocity, no noise


def test_the_torque_sensor_quantises_tau_s_exactly():
    res = 0.05
    tr = run({"sensors.torque_resolution": res, "observer.level": "torque_sensor"})
    tau, ts = tr.signals["tau_s"], tr.signals["tau_s_sensed"]
    assert np.isfinite(tau).all() and np.abs(tau).max() > 10.0
    assert_on_grid(ts, res)
    err = np.abs(ts - tau)
    assert err.max() <= res / 2 + 1e-15 * np.abs(tau).max()
    assert err.max() > 0.45 * res
    assert np.array_equal(ts, quantised(tau, res))


def test_the_command_resolution_quantises_the_delivered_torque():
    c = 0.1
    tr = run({"actuators.resolution": c})           # bandwidth 0: no lag
    u, ua = tr.signals["u"], tr.signals["u_actuator"]
    assert_on_grid(ua, c)
    err = np.abs(ua - u)
    assert err.max() <= c / 2 + 1e-15 * np.abs(u).max()
    assert err.max() > 0.45 * c
    assert np.array_equal(ua, quantised(u, c))
    assert np.array_equal(tr.signals["f_a"], np.zeros_like(u))            # no fault: nothing but the command


# ----------------------------------------------------------------------------- delay

def delayed(x, k):
    """x[s - k], the first sample's value before it exists."""
    return np.concatenate([np.repeat(x[:1], k, axis=0), x[:-k]])


def test_the_delay_is_exactly_k_samples_per_joint():
    k, r, res = 3, 1e-3, 0.05
    tr = run({"sensors.position_resolution": r, "sensors.torque_resolution": res, "sensors.delay": k,
              "sensors.per_joint": [{"joint": 2, "delay": 1}], "observer.level": "torque_sensor"})
    s = tr.signals
    for j, d in ((0, k), (1, 1)):
        assert np.array_equal(s["q_sensed"][:, j], delayed(quantised(s["q"][:, j], r), d))
        assert np.array_equal(s["dq_sensed"][:, j], delayed(s["dq"][:, j], d))
        assert np.array_equal(s["tau_s_sensed"][:, j], delayed(quantised(s["tau_s"][:, j], res), d))
    # not the undelayed signal: the arm moves by far more than a count in 3 samples
    assert np.max(np.abs(s["q_sensed"][:, 0] - quantised(s["q"][:, 0], r))) >= r


# ----------------------------------------------------------------------------- velocity from the position

def test_the_unfiltered_difference_is_the_backward_difference_of_the_sensed_position():
    tr = run({"sensors.position_resolution": 1e-6, "sensors.velocity": "difference"})
    qs, dqs, dq = tr.signals["q_sensed"], tr.signals["dq_sensed"], tr.signals["dq"]
    assert np.array_equal(dqs[0], dq[0])                  # the known initial velocity
    ref = (qs[1:] - qs[:-1]) / TS
    np.testing.assert_allclose(dqs[1:], ref, rtol=1e-12, atol=0.0)
    assert_on_grid(dqs[1:] * TS, 1e-6)                    # whole counts per period
    assert np.max(np.abs(dqs - dq)) > 1e-3                # not the true velocity


@pytest.mark.parametrize("cutoff", [200.0, 1000.0])
def test_the_filtered_difference_obeys_its_first_order_recursion(cutoff):
    tr = run({"sensors.position_resolution": 1e-6, "sensors.velocity": "difference",
              "sensors.velocity_cutoff": cutoff})
    qs, y, dq = tr.signals["q_sensed"], tr.signals["dq_sensed"], tr.signals["dq"]
    a = math.exp(-2.0 * math.pi * cutoff * TS)
    x = (qs[1:] - qs[:-1]) / TS
    assert np.array_equal(y[0], dq[0])
    np.testing.assert_allclose(y[1:], a * y[:-1] + (1.0 - a) * x, rtol=0.0, atol=1e-12 * np.abs(y).max())
    assert np.max(np.abs(y[1:] - x)) > 0.01 * np.abs(x).max()          # the filter acts


# ----------------------------------------------------------------------------- noise

def check_white(e, sigma, n):
    """Sample mean, variance and lag-1 autocorrelation of a white stream of RMS sigma, 5-sigma bounds."""
    assert abs(e.mean()) <= 5.0 * sigma / math.sqrt(n)
    assert abs(e.var() - sigma ** 2) <= 5.0 * sigma ** 2 * math.sqrt(2.0 / n)
    rho = np.corrcoef(e[1:], e[:-1])[0, 1]
    assert abs(rho) <= 5.0 / math.sqrt(n)


def test_the_torque_noise_bias_and_scale_error_are_the_declared_ones():
    sigma, b, c, seed, run_ = 0.05, 0.3, 0.02, 7, 3
    tr = run({"sensors.torque_noise": sigma, "sensors.torque_bias": b, "sensors.torque_scale": c,
              "observer.level": "torque_sensor", "seed": seed, "run": run_})
    tau, ts = tr.signals["tau_s"], tr.signals["tau_s_sensed"]
    e = ts - ((1.0 + c) * tau + b)
    for j in range(2):
        check_white(e[:, j], sigma, N)
        # the stream of (seed, run, joint, torque), one value per controller sample
        ref = sigma * noise.normals(seed, run_, j, H.S_TORQUE, 0, N)
        np.testing.assert_allclose(e[:, j], ref, rtol=0.0, atol=1e-14 * (1.0 + np.abs(tau).max()))


def test_the_measured_velocity_noise_is_the_declared_one():
    sigma, seed = 0.02, 11
    tr = run({"sensors.velocity_noise": sigma, "seed": seed})
    e = tr.signals["dq_sensed"] - tr.signals["dq"]
    for j in range(2):
        check_white(e[:, j], sigma, N)
        ref = sigma * noise.normals(seed, 0, j, H.S_VELOCITY, 0, N)
        np.testing.assert_allclose(e[:, j], ref, rtol=0.0, atol=1e-14 * (1.0 + np.abs(tr.signals["dq"]).max()))
    assert np.array_equal(tr.signals["q_sensed"], tr.signals["q"])


def test_the_torque_sensor_filter_obeys_its_first_order_recursion():
    fb, b, c = 300.0, 0.3, 0.02
    tr = run({"sensors.torque_bandwidth": fb, "sensors.torque_bias": b, "sensors.torque_scale": c,
              "observer.level": "torque_sensor"})
    y, tau = tr.signals["tau_s_sensed"], tr.signals["tau_s"]
    a = math.exp(-2.0 * math.pi * fb * TS)
    x = (1.0 + c) * tau + b
    assert np.array_equal(y[0], x[0])                     # the filter starts at its first input
    np.testing.assert_allclose(y[1:], a * y[:-1] + (1.0 - a) * x[1:], rtol=0.0, atol=1e-12 * np.abs(y).max())
    assert np.max(np.abs(y - x)) > 1.0                    # a lag of 0.5 ms on torques of 100 N m


def test_each_module_acts_on_what_its_sensors_read():
    """The PID baseline's law, u = KP e + KI int e + KD de, on the recorded sensed signals gives the
    recorded command exactly; on the true signals it does not."""
    sc = base().replace({"controller.kind": "pid", "sensors.position_resolution": 1e-4, "sensors.delay": 2,
                         "sensors.velocity": "difference", "sensors.velocity_cutoff": 500.0})
    b, tr = sim.build(sc), sim.simulate(sc)
    assert tr.completed
    s = tr.signals
    terms, counts, offsets = b.trajectory
    ref = np.array([[reference(terms, counts, offsets, i, t)[:2] for i in range(2)] for t in tr.t])   # (N, 2, 2)
    assert np.array_equal(ref[:, :, 0], s["q_d"])

    def pid(q, dq):
        u = np.empty_like(q)
        for i in range(2):
            p, integral = b.params[i], 0.0
            for k in range(q.shape[0]):
                e = ref[k, i, 0] - q[k, i]
                u[k, i] = p[L.PID_KP] * e + p[L.PID_KI] * integral + p[L.PID_KD] * (ref[k, i, 1] - dq[k, i])
                integral += TS * e
        return u

    scale = np.abs(s["u"]).max()
    np.testing.assert_allclose(pid(s["q_sensed"], s["dq_sensed"]), s["u"], rtol=0.0, atol=1e-12 * scale)
    assert np.abs(pid(s["q"], s["dq"]) - s["u"]).max() > 0.1 * scale


# ----------------------------------------------------------------------------- actuators

def test_the_hardware_rows_hold_the_declared_figures():
    sc = base().replace({"actuators.bandwidth": 50.0, "actuators.per_joint": [{"joint": 2, "bandwidth": 200.0}],
                         "sensors.velocity": "difference", "sensors.velocity_cutoff": 100.0,
                         "sensors.torque_bandwidth": 40.0, "sensors.delay": 2})
    hw = sim.build(sc).hw
    dt = sc.simulation["dt"]
    for i, f in enumerate((50.0, 200.0)):
        assert hw[i, H.H_ACT_KEEP] == pytest.approx(math.exp(-2.0 * math.pi * f * dt), rel=1e-15)
        assert hw[i, H.H_ACT_MEAN] == pytest.approx(-math.expm1(-2.0 * math.pi * f * dt) / (2.0 * math.pi * f * dt), rel=1e-15)
        assert hw[i, H.H_VEL_KEEP] == pytest.approx(math.exp(-2.0 * math.pi * 100.0 * TS), rel=1e-15)
        assert hw[i, H.H_TAU_KEEP] == pytest.approx(math.exp(-2.0 * math.pi * 40.0 * TS), rel=1e-15)
        assert hw[i, H.H_VEL_DIFF] == 1.0 and hw[i, H.H_DELAY] == 2.0


def step_means(c, start, w, dt, steps):
    """Mean over each step of tau(t) = c + (start - c) e^(-w t), the response of a first-order loop."""
    t0 = np.arange(steps) * dt
    return c + (start - c) * np.exp(-w * t0) * (-np.expm1(-w * dt)) / (w * dt)


@pytest.mark.parametrize("resolution", [0.0, 0.25])
def test_the_torque_loop_holds_the_exact_mean_of_its_step_response(resolution):
    f, dt = 50.0, 1e-4
    w = 2.0 * math.pi * f
    sc = base().replace({"actuators.bandwidth": f, "actuators.resolution": resolution})
    hw = sim.build(sc).hw
    u = np.array([3.1, -2.0])
    c = quantised(u, resolution) if resolution else u
    act, held, given = np.zeros(2), np.zeros(2), np.zeros(2)
    steps = 400                                   # 40 ms: about 12 time constants
    out = np.empty((2 * steps, 2))
    H.commands(hw, u, given)
    assert np.array_equal(given, c)
    for k in range(steps):
        H.actuate(hw, given, act, held)
        out[k] = held
    after = act.copy()
    u2 = np.array([-1.0, 0.5])                    # then a step to another command
    c2 = quantised(u2, resolution) if resolution else u2
    H.commands(hw, u2, given)
    for k in range(steps):
        H.actuate(hw, given, act, held)
        out[steps + k] = held
    for j in range(2):
        np.testing.assert_allclose(after[j], c[j] * -np.expm1(-w * steps * dt), rtol=1e-12)
        np.testing.assert_allclose(out[:steps, j], step_means(c[j], 0.0, w, dt, steps), rtol=0.0, atol=1e-12 * abs(c[j]))
        np.testing.assert_allclose(out[steps:, j], step_means(c2[j], after[j], w, dt, steps), rtol=0.0,
                                   atol=1e-12 * (abs(c[j]) + abs(c2[j])))
    # an independent quadrature of the first steps
    for k in range(3):
        m = quad(lambda t: c[0] * -math.expm1(-w * t), k * dt, (k + 1) * dt, epsabs=0.0, epsrel=1e-13)[0] / dt
        assert out[k, 0] == pytest.approx(m, rel=1e-11)


def replay_torque_loop(u, keep, rate, sub_steps):
    """What the torque loop delivers at each recorded sample for the recorded commands (held for
    ``sub_steps`` plant steps each), from the loop's recursion: the step mean, then the state."""
    state = np.zeros(u.shape[1])
    out = np.empty_like(u)
    for s in range(u.shape[0]):
        for m in range(sub_steps):
            start = state - u[s]
            if m == 0:
                out[s] = u[s] + start * (1.0 - keep) / rate
            state = u[s] + start * keep
    return out


def test_a_lagging_actuator_follows_the_command_through_its_recursion():
    f = 50.0
    tr = run({"actuators.bandwidth": f})
    w, dt = 2.0 * math.pi * f, TS
    u, ua = tr.signals["u"], tr.signals["u_actuator"]
    ref = replay_torque_loop(u, math.exp(-w * dt), w * dt, 1)
    np.testing.assert_allclose(ua, ref, rtol=0.0, atol=1e-12 * np.abs(u).max())
    assert np.max(np.abs(ua - u)) > 1.0           # the lag shows


def test_a_lagging_actuator_between_control_samples():
    """Control period 1 ms over steps of 0.1 ms: the command is held for 10 steps of the loop."""
    f = 100.0
    tr = sim.simulate(base().replace({"actuators.bandwidth": f, "simulation.control_period": 1e-3,
                                      "controller.kind": "pid"}))
    assert tr.completed and len(tr.t) == 250
    w, dt = 2.0 * math.pi * f, 1e-4
    u, ua = tr.signals["u"], tr.signals["u_actuator"]
    ref = replay_torque_loop(u, math.exp(-w * dt), w * dt, 10)
    np.testing.assert_allclose(ua, ref, rtol=0.0, atol=1e-12 * np.abs(u).max())


def test_the_recorded_f_a_is_the_fault_alone_behind_a_lagging_actuator():
    v, onset = 8.0, 0.1
    sc = base().replace({"actuators.bandwidth": 50.0,
                         "faults": [{"joint": 2, "onset": onset, "kind": "bias", "value": v}]})
    tr = sim.simulate(sc)
    assert tr.completed
    t, fa, ua, u = tr.t, tr.signals["f_a"], tr.signals["u_actuator"], tr.signals["u"]
    after = t >= onset - 1e-12
    assert after.sum() == 1500
    assert np.array_equal(fa[~after], np.zeros_like(fa[~after])) and np.array_equal(fa[:, 0], np.zeros(N))
    # delivered (u_actuator + v) minus u_actuator, as floating point gives it: v to rounding
    assert np.array_equal(fa[after, 1], (ua[after, 1] + v) - ua[after, 1])
    assert np.max(np.abs(fa[after, 1] - v)) <= 2.0 * np.finfo(float).eps * (np.abs(ua[after, 1]).max() + v)
    assert np.max(np.abs(ua[after, 1] - u[after, 1])) > 1.0    # delivered minus commanded is not the fault


def test_a_loss_of_effectiveness_acts_on_the_delivered_torque():
    k, onset = 0.25, 0.1
    sc = base().replace({"actuators.bandwidth": 50.0,
                         "faults": [{"joint": 1, "onset": onset, "kind": "loss_of_effectiveness", "k": k}]})
    tr = sim.simulate(sc)
    assert tr.completed
    after = tr.t >= onset - 1e-12
    fa, ua = tr.signals["f_a"][:, 0], tr.signals["u_actuator"][:, 0]
    assert np.array_equal(fa[~after], np.zeros((~after).sum()))
    assert np.array_equal(fa[after], (1.0 - k) * ua[after] - ua[after])


@pytest.mark.parametrize("delay", [1, 2])
def test_a_lagging_module_pairs_its_measurements_with_its_commands_of_then(delay):
    """The torque-sensor observer (J = 0 on configuration A: the residual is u - F - tau_s) on
    measurements d samples old: paired with the command held d samples ago it recovers the
    constant 8 N m fault to rounding; paired with the latest command it would report the
    command's change over the delay (tens of N m under the paper's switching gains)."""
    sc = shortened(shipped("paper_config_a"), 1.0, onset=0.5).replace(
        {"observer.level": "torque_sensor", "sensors.delay": delay})
    tr = sim.simulate(sc)
    assert tr.completed, tr.message
    late = tr.t >= 0.6
    assert np.abs(tr.f_a[late, 0] - 8.0).max() < 1e-12
    assert np.abs(tr.f_a_hat[late] - tr.f_a[late]).max() < 1e-9
    assert np.abs(np.diff(tr.u[late, 0])).max() > 1.0     # the command does change from sample to sample
