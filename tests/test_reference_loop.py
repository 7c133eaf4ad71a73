"""benchmarks/reference_loop.py, the plain-Python reference of configuration A's closed loop,
against the compiled engine, and its three integrations against each other."""
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from dftc.io import scenario
from dftc.engine import sim

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "reference_loop.py"


def _load():
    spec = importlib.util.spec_from_file_location("reference_loop", _PATH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


R = _load()


@pytest.fixture(scope="module")
def case():
    """Configuration A, 0.05 s (500 samples of 1e-4 s), the fault onset moved to 0.02 s."""
    raw = scenario.shipped("paper_config_a").to_dict()
    raw["faults"][0]["onset"] = 0.02
    raw["simulation"]["duration"] = 0.05
    sc = scenario.from_dict(raw)
    ref = R.ReferenceLoop(sc)
    return sc, ref, ref.run_rk4()


def test_rk4_reference_matches_the_compiled_engine(case):
    sc, ref, (t, q, dq, u) = case
    tr = sim.simulate(sc)
    assert q.shape == tr.q.shape == (500, 2)
    assert np.any(tr.f_a[:, 0] == 8.0) and np.any(tr.f_a[:, 0] == 0.0)   # fault inside the window
    np.testing.assert_array_equal(t, tr.t)
    assert np.max(np.abs(q - tr.q)) <= 1e-9
    assert np.max(np.abs(dq - tr.dq)) <= 1e-9
    assert np.max(np.abs(u - tr.u)) <= 1e-9 * np.max(np.abs(tr.u))


def test_python_control_system_matches_rk4(case):
    _, ref, (t, q, dq, _) = case
    n = 100
    tp, qp, dqp = ref.run_python_control(n)
    assert qp.shape == (n + 1, 2)
    np.testing.assert_allclose(tp[:n], t[:n], rtol=0, atol=1e-15)
    assert np.max(np.abs(qp[:n] - q[:n])) <= 1e-12
    assert np.max(np.abs(dqp[:n] - dq[:n])) <= 1e-12
    assert np.max(np.abs(qp[n] - q[n])) <= 1e-12           # the state after the last update


def test_python_control_update_works_from_its_state_alone(case):
    _, ref, _ = case
    system = ref.python_control_system()
    z0 = np.concatenate([ref.q0, ref.dq0, ref.initial_states().ravel()])
    z1 = system.dynamics(0.0, z0, [])
    before = ref.states.copy()
    assert np.array_equal(system.dynamics(0.0, z0, []), z1)             # no hidden state
    z2 = system.dynamics(ref.Ts, z1, [])
    assert np.array_equal(system.dynamics(ref.Ts, z1, []), z2)
    assert np.array_equal(ref.states, before)                           # the loop object is untouched


def test_tight_solve_ivp_agrees_with_rk4(case):
    # measured over the 500 samples, the fault onset at sample 200 included: |dq| 3.4e-10,
    # |q| 2.9e-11, u 1.8e-10 relative; the difference is RK4's truncation error at dt = 1e-4.
    # (A fault switched on by stage time instead of by step would kick dq by ~1e-3 at the onset.)
    _, ref, (t, q, dq, u) = case
    n = 500
    ts, qs, dqs, us = ref.run_solve_ivp(n, method="DOP853", rtol=1e-10, atol=1e-12)
    np.testing.assert_array_equal(ts, t[:n])
    assert np.max(np.abs(qs - q[:n])) <= 1e-9
    assert np.max(np.abs(dqs - dq[:n])) <= 1e-9
    assert np.max(np.abs(us - u[:n])) <= 1e-9 * np.max(np.abs(u[:n]))
