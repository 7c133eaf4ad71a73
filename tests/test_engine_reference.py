"""The compiled loop against a plain-Python loop built from the public pieces.

The reference drives one JointModule per joint with that joint's own signals only, integrates
the closed-form plant with its own RK4, and evaluates the fault with the expression's pure-Python
evaluator, so it checks the loop's orchestration: sampling, zero-order hold, RK4 stages, fault
timing (a fault acts from the first plant step at or after its onset) and recording.
"""
import numpy as np

from dftc.io import scenario
from dftc.engine import sim
from dftc.engine.joint_module import JointModule
from dftc.robot.closed_form import config_a_params, two_link_forward_dynamics
from dftc.robot.friction import friction_eq63
from dftc.engine.trajectory import reference


def _python_loop(sc, n_steps):
    b = sim.build(sc)
    terms, counts, offsets = b.trajectory
    dt = sc.simulation["dt"]
    Ts = sc.simulation["control_period"]
    modules = [JointModule(b.params[i], b.networks, Ts) for i in range(2)]
    q, dq = b.q0.copy(), b.dq0.copy()
    for i, m in enumerate(modules):
        m.reset(q[i], dq[i])
    p = config_a_params()
    fault, prog = sc.faults[0], sc.programs[0]

    k_on = int(np.ceil(fault["onset"] / dt - 1e-9))   # the first plant step the fault acts in

    def accel(k, t, q, dq, u):
        tau = u.copy()
        j = fault["joint"] - 1
        if k >= k_on:                                  # every RK4 stage of that step and later
            tau[j] += prog.evaluate(q[j], dq[j], t, max(t - fault["onset"], 0.0))
        for i in range(2):
            tau[i] -= friction_eq63(*b.plant.friction[i, :5], q[i], dq[i])
        out = np.zeros(2)
        two_link_forward_dynamics(p, q, dq, tau, out)
        return out

    qs, us = [], []
    u = np.zeros(2)
    for k in range(n_steps):
        t = k * dt
        if k % b.ctrl_every == 0:
            for i, m in enumerate(modules):
                qd, dqd, ddqd = reference(terms, counts, offsets, i, t)
                u[i] = m.step(q[i], dq[i], qd, dqd, ddqd)      # joint i's own signals only
            qs.append(q.copy())
            us.append(u.copy())
        a1 = accel(k, t, q, dq, u)
        v1 = dq
        a2 = accel(k, t + 0.5 * dt, q + 0.5 * dt * v1, dq + 0.5 * dt * a1, u)
        v2 = dq + 0.5 * dt * a1
        a3 = accel(k, t + 0.5 * dt, q + 0.5 * dt * v2, dq + 0.5 * dt * a2, u)
        v3 = dq + 0.5 * dt * a2
        a4 = accel(k, t + dt, q + dt * v3, dq + dt * a3, u)
        v4 = dq + dt * a3
        q = q + dt / 6.0 * (v1 + 2.0 * v2 + 2.0 * v3 + v4)
        dq = dq + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return np.array(qs), np.array(us)


def test_compiled_loop_matches_a_python_loop_of_joint_modules():
    raw = scenario.shipped("paper_config_a").to_dict()
    raw["faults"][0]["onset"] = 0.02
    raw["simulation"].update(duration=0.06, control_period=2e-4)   # 2 plant steps per sample
    sc = scenario.from_dict(raw)
    tr = sim.simulate(sc)
    n = int(round(0.06 / 1e-4))
    q_ref, u_ref = _python_loop(sc, n)
    assert q_ref.shape == tr.q.shape
    assert np.any(tr.f_a[:, 0] == 8.0) and np.any(tr.f_a[:, 0] == 0.0)
    np.testing.assert_allclose(tr.q, q_ref, rtol=0, atol=1e-12)   # bit-identical here
    np.testing.assert_allclose(tr.u, u_ref, rtol=1e-12, atol=1e-9)


def test_a_fault_acts_from_its_onset_step_and_not_before():
    from dftc.components.faults import onset_step
    assert onset_step(6.0, 1e-4) == 60000 and onset_step(0.02, 1e-4) == 200
    assert onset_step(0.00015, 1e-4) == 2 and onset_step(0.0, 1e-4) == 0
    raw = scenario.shipped("paper_config_a").to_dict()
    raw["faults"][0]["onset"] = 0.02
    raw["simulation"]["duration"] = 0.03
    faulty = sim.simulate(scenario.from_dict(raw))
    raw["faults"] = []
    healthy = sim.simulate(scenario.from_dict(raw))
    k = 200                                             # the sample at t = onset
    assert faulty.t[k] == 0.02
    # the state at the onset sample is untouched by the fault (no stage of the step before it
    # sees the fault), the delivered torque from it on carries the full fault
    assert np.array_equal(faulty.q[:k + 1], healthy.q[:k + 1])
    assert np.array_equal(faulty.dq[:k + 1], healthy.dq[:k + 1])
    assert np.all(faulty.f_a[:k, 0] == 0.0) and np.all(faulty.f_a[k:, 0] == 8.0)
    assert not np.array_equal(faulty.dq[k + 1], healthy.dq[k + 1])


_UNCOMPILED = """
import json
from dftc.io import scenario
from dftc.engine import sim
sc = scenario.shipped("{name}").replace({{"simulation.duration": 0.01,
                                          "faults": [{{"joint": 1, "onset": 0.005, "expression": "3*sin(20*t) + q"}}]}})
tr = sim.simulate(sc)
print(json.dumps({{"q": tr.q.tolist(), "u": tr.u.tolist(), "fa_hat": tr.signals["f_a_hat"].tolist()}}))
"""


def test_the_engine_uncompiled_gives_the_compiled_run():
    """dftc's own source in plain Python (NUMBA_DISABLE_JIT=1: the arena, the borrowed inputs and
    the expression stack as Python objects) reproduces the compiled closed form and chain runs."""
    import json
    import os
    import subprocess
    import sys
    for name in ("paper_config_a", "paper_config_b"):
        out = subprocess.run([sys.executable, "-c", _UNCOMPILED.format(name=name)], capture_output=True, text=True,
                             env=dict(os.environ, NUMBA_DISABLE_JIT="1"), timeout=300)
        assert out.returncode == 0, out.stderr[-2000:]
        py = json.loads(out.stdout.splitlines()[-1])
        sc = scenario.shipped(name).replace({"simulation.duration": 0.01, "faults": [
            {"joint": 1, "onset": 0.005, "expression": "3*sin(20*t) + q"}]})
        tr = sim.simulate(sc)
        assert len(py["q"]) == len(tr.q) == 100
        for key, got in (("q", tr.q), ("u", tr.u), ("fa_hat", tr.signals["f_a_hat"])):
            np.testing.assert_allclose(np.array(py[key]), got, rtol=1e-12, atol=1e-12, err_msg=f"{name} {key}")
