"""A run that meets a non-finite or out-of-bound value stops cleanly on every arm, single or in a
batch, and keeps what it computed: the trace up to there, completed = False and a message with
the time, the joint, why and the state."""
from __future__ import annotations

import functools
import json
import re
import warnings

import numpy as np
import pytest
from numba import njit, prange

from dftc.engine import batch, layout as L, sim
from dftc.io import scenario
from dftc.components.faults import onset_step
from dftc.robot.chain import _cholesky_solve_inplace, forward_dynamics, forward_dynamics_crba, workspace_size
from dftc.robot.closed_form import config_a_params, two_link_forward_dynamics
from dftc.robot.plant import build_plant

from helpers import run_main, to_toml

DURATION = 0.08
ONSET = 0.03
DT = 1e-4                  # every arm below steps, samples and records at 1e-4 s
BAD_EXPRESSIONS = ("1/0", "exp(1000)", "log(-1)", "1e308*dq")
ARMS = ("config_a", "config_a_chain", "config_b", "modular_3dof", "ur5")
FAULTY_JOINT = {"config_a": 2, "config_a_chain": 2, "config_b": 3, "modular_3dof": 2, "ur5": 2}
STATE_MESSAGE = re.compile(
    r"^diverged at t = (\S+) s on joint (\d+) \((.*?)\); q = (\S+) rad, dq = (\S+) rad/s under the command "
    r"u = (\S+) N m and f_a = (\S+) N m.*; the trace keeps the (\d+) samples before it, the last at t = (\S+) s$")


@functools.lru_cache(maxsize=None)
def arm(name: str) -> scenario.Scenario:
    """The arm's shipped scenario, DURATION s long, without faults, recording every sample."""
    shipped = {"config_a": "paper_config_a", "config_a_chain": "paper_config_a", "config_b": "paper_config_b",
               "modular_3dof": "modular_3dof", "ur5": "ur5_arm"}[name]
    changes = {"simulation.duration": DURATION, "simulation.record_every": 1, "faults": [], "name": name}
    if name == "config_a_chain":
        changes["robot.model"] = "config_a_chain"
    sc = scenario.shipped(shipped).replace(changes)
    assert sc.simulation["dt"] == sc.simulation["control_period"] == DT
    return sc


def faulted(name: str, expression: str, tag: str = "bad") -> scenario.Scenario:
    return arm(name).replace({"faults": [{"joint": FAULTY_JOINT[name], "onset": ONSET, "expression": expression}],
                              "name": f"{name}_{tag}"})


@functools.lru_cache(maxsize=None)
def fault_free(name: str):
    return sim.simulate(arm(name))


def assert_same_runs(a, b):
    """Bit for bit: the same steps, end, message and every recorded sample."""
    assert (a.steps, a.completed, a.message) == (b.steps, b.completed, b.message)
    assert np.array_equal(a.t, b.t)
    for key in a.signals:
        assert np.array_equal(a.signals[key], b.signals[key], equal_nan=True), key


# ----------------------------------------------------------------------------- the plant gives NaN, never raises

def test_plant_kernels_answer_nan_instead_of_raising():
    chain = build_plant("config_b", np.zeros((4, 5))).chain
    A = chain.arrays()
    work = np.zeros(workspace_size(4))
    for q in (np.array([0.1, np.nan, 0.3, 0.2]), np.array([np.inf, 0.0, 0.0, 0.0])):
        for kernel in (forward_dynamics, forward_dynamics_crba):
            ddq = np.zeros(4)
            kernel(*A, q, np.zeros(4), np.zeros(4), ddq, work)
            assert np.isnan(ddq).all(), kernel.__name__
    y = np.zeros(2)
    _cholesky_solve_inplace(np.array([[1.0, 2.0], [2.0, 1.0]]), np.ones(2), y)     # indefinite
    assert np.isnan(y).all()
    ddq = np.zeros(2)
    two_link_forward_dynamics(config_a_params(), np.array([np.nan, 0.0]), np.zeros(2), np.zeros(2), ddq)
    assert np.isnan(ddq).all()
    # finite inputs are untouched: the chain's forward dynamics still inverts M (CRBA reference)
    q, dq, tau = np.array([0.3, -0.2, 0.5, 0.1]), np.array([0.1, 0.2, -0.3, 0.4]), np.array([1.0, -2.0, 0.5, 0.3])
    ddq, ref = np.zeros(4), np.zeros(4)
    forward_dynamics(*A, q, dq, tau, ddq, work)
    forward_dynamics_crba(*A, q, dq, tau, ref, work)
    np.testing.assert_allclose(ddq, ref, rtol=1e-10, atol=1e-12)


@njit(parallel=True)
def _parallel_forward_dynamics(R0, p0, axis, mass, com, inertia, gravity, armature, q, out, work):
    for b in prange(q.shape[0]):
        forward_dynamics(R0, p0, axis, mass, com, inertia, gravity, armature, q[b], q[b], q[b], out[b], work[b])


def test_a_nan_configuration_in_a_parallel_loop_spoils_only_its_own_row():
    A = build_plant("config_b", np.zeros((4, 5))).chain.arrays()
    q = np.full((4, 4), 0.2)
    q[2, 1] = np.nan
    out = np.zeros((4, 4))
    _parallel_forward_dynamics(*A, q, out, np.zeros((4, workspace_size(4))))   # no exception in prange
    assert np.isnan(out[2]).all()
    assert np.isfinite(np.delete(out, 2, axis=0)).all()


# ----------------------------------------------------------------------------- a fault that is not a number

@pytest.mark.parametrize("expression", BAD_EXPRESSIONS)
@pytest.mark.parametrize("name", ARMS)
def test_a_non_finite_fault_stops_the_run_and_keeps_what_came_before(name, expression):
    tr = sim.simulate(faulted(name, expression))
    k0 = onset_step(ONSET, DT)                      # the first plant step the fault acts in
    assert not tr.completed
    assert tr.steps == k0 + 1                       # its end state is not finite (or far out of bounds)
    found = STATE_MESSAGE.match(tr.message)
    assert found, tr.message
    t, joint, why, q, dq, u, fa, kept, t_last = found.groups()
    assert float(t) == pytest.approx((k0 + 1) * DT, abs=1e-12)
    assert int(joint) == FAULTY_JOINT[name]
    assert why == "its state is not finite after a plant step" or why.startswith(("|q| >", "|dq| >"))
    assert not abs(float(fa)) < 1e300             # the fault torque it met: inf, NaN or ~1e308
    assert np.isfinite(float(u))
    assert int(kept) == len(tr.t) == k0 + 1         # the samples up to the onset, that one included
    assert float(t_last) == pytest.approx(tr.t[-1]) and tr.t[-1] == pytest.approx(ONSET)
    # before the onset, bit for bit the run without the fault; at the onset sample only the
    # delivered torque (and the coupling computed from its acceleration) differ
    ref = fault_free(name)
    for key, x in tr.signals.items():
        assert np.array_equal(x[:k0], ref.signals[key][:k0], equal_nan=True), key
        if key not in ("f_a", "coupling"):
            assert np.array_equal(x[k0], ref.signals[key][k0], equal_nan=True), key
    j = FAULTY_JOINT[name] - 1
    assert not abs(tr.f_a[k0, j]) < 1e300
    assert np.all(np.delete(tr.f_a[k0], j) == 0.0)


@pytest.mark.parametrize("variant", [{"observer.level": "torque_sensor"}, {"observer.level": "model_based"},
                                     {"controller.kind": "computed_torque"}, {"controller.kind": "pid"}],
                         ids=["torque_sensor", "model_based", "computed_torque", "pid"])
def test_observer_levels_and_centralized_controllers_stop_cleanly(variant):
    tr = sim.simulate(faulted("config_b", "1/0").replace(variant))
    assert not tr.completed and tr.steps == onset_step(ONSET, DT) + 1
    assert STATE_MESSAGE.match(tr.message), tr.message
    assert int(STATE_MESSAGE.match(tr.message).group(2)) == FAULTY_JOINT["config_b"]


@pytest.mark.parametrize("expression, value", [("atan(1/0)", "1.5707963267948966"), ("tanh(exp(1000))", "1"),
                                               ("exp(-1000)*q", "0"), ("min(1/0, 4)", "4")])
def test_harmless_non_finite_intermediates_run_as_their_value(expression, value):
    """IEEE arithmetic in the fault program: inf inside an expression whose value is finite
    delivers exactly that value."""
    a = sim.simulate(faulted("config_b", expression))
    b = sim.simulate(faulted("config_b", value))
    assert a.completed and a.message == ""
    assert_same_runs(a, b)


def test_a_full_record_names_the_last_sample():
    """When the divergence comes after the last recorded sample, the message gives that sample."""
    sc = faulted("config_b", "1/0").replace({"simulation.record_every": 100, "faults[0].onset": 0.0751})
    tr = sim.simulate(sc)
    assert not tr.completed and len(tr.t) == 8 and tr.steps == 752
    assert re.match(r"diverged at t = 0\.0752 s on joint 3 \(\|q\| > 100 rad or \|dq\| > 10000 rad/s, or not "
                    r"finite\); q = \S+ rad, dq = \S+ rad/s, u = \S+ N m at the last sample; the trace keeps the 8 "
                    r"samples before it, the last at t = 0\.07 s$", tr.message), tr.message
    assert f"q = {tr.q[-1, 2]:.4g} rad" in tr.message


# ----------------------------------------------------------------------------- a command that is not a number

def _with_gain(key: int, value: float):
    """``sim.build`` whose parameter rows carry ``value`` at ``key`` for runs named 'gain_*': a gain
    the scenario checks would refuse, to check the loop's own guard."""
    build = sim.build

    def edited(sc):
        b = build(sc)
        if sc.name.startswith("gain_"):
            b.params[:, key] = value
        return b
    return edited


def test_a_non_finite_command_stops_at_that_sample_single_and_batch(monkeypatch):
    """A 1e308 gain on a torque-limited arm (UR5): the commands saturate, the state stays finite,
    and the first NaN command stops the run at that sample, before it is recorded."""
    monkeypatch.setattr(sim, "build", _with_gain(L.K2, 1e308))
    monkeypatch.setattr(batch, "build", sim.build)
    bad = arm("ur5").replace("name", "gain_k2")
    alone = sim.simulate(bad)
    assert not alone.completed
    found = re.match(r"^diverged at t = (\S+) s on joint (\d+) \(its torque command is not finite\); the command "
                     r"u = nan N m at q = (\S+) rad, dq = (\S+) rad/s; the trace keeps the (\d+) samples before it",
                     alone.message)
    assert found, alone.message
    kept = int(found.group(5))
    assert kept == len(alone.t) == alone.steps >= 2      # one sample per step; stopped at a sample
    assert float(found.group(1)) == pytest.approx(alone.steps * DT, abs=1e-12)
    limit = np.array([j["torque_limit"] for j in arm("ur5").joints])
    assert np.isfinite(alone.u).all() and np.all(np.abs(alone.u) <= limit)
    assert np.isfinite(alone.q).all() and np.isfinite(alone.dq).all()
    others = [faulted("ur5", "8", "good"), faulted("ur5", "1/0")]
    runs = batch.simulate_many([others[0], bad, others[1]], threads=2)
    assert_same_runs(runs[1], alone)
    for sc, tr in zip(others, (runs[0], runs[2])):
        assert_same_runs(tr, sim.simulate(sc))
    assert runs[0].completed


# ----------------------------------------------------------------------------- batches

@pytest.mark.parametrize("name", ["config_a", "config_b", "modular_3dof"])
def test_bad_runs_of_a_batch_stop_only_themselves(name):
    """Every bad run of a batch stops alone; the others complete; each run is bit-identical to
    its single run."""
    scs = [faulted(name, "8", "good_0")]
    scs += [faulted(name, e, f"bad_{k}") for k, e in enumerate(BAD_EXPRESSIONS)]
    scs += [faulted(name, "3*sin(20*t)", "good_1"), arm(name)]
    runs = batch.simulate_many(scs, threads=2)
    for sc, tr in zip(scs, runs):
        assert tr.completed == ("bad" not in sc.name), sc.name
        assert_same_runs(tr, sim.simulate(sc))


# ----------------------------------------------------------------------------- the command line

def test_cli_keeps_what_a_diverged_chain_run_computed(tmp_path, capsys):
    sc = faulted("config_b", "exp(1000)", "doomed")
    path = tmp_path / "doomed.toml"
    path.write_text(to_toml(sc.to_dict()), encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("error")                # metrics and figures of inf/NaN samples: no warning
        code, out, err = run_main(["run", path, "--out", tmp_path / "out"], capsys)
    assert code == 1
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    alone = sim.simulate(sc)
    assert err.strip() == f"dftc: {sc.name}: {alone.message}"
    d = tmp_path / "out" / sc.name
    m = json.loads((d / "metrics.json").read_text(encoding="utf-8"))
    assert m["completed"] is False and m["message"] == alone.message
    with np.load(d / "trace.npz") as z:
        assert not bool(z["completed"]) and str(z["message"]) == alone.message
        assert np.array_equal(z["q"], alone.q) and np.array_equal(z["f_a"], alone.f_a, equal_nan=True)
    for png in ("fault_estimate.png", "tracking.png", "errors_torque.png"):
        assert (d / png).stat().st_size > 10_000
