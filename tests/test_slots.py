"""User components called through the cached loop's slots (engine/slots.py).

A user component that is a copy of a built-in (the same step functions, declared as a user's)
runs through a slot, compiled apart from the loop, where the built-in is inlined: the two runs
must agree bit for bit. The loop's dispatch must not depend on which user components are
registered (that is what lets one cached loop serve every edit), and a set larger than the slots
falls back to a loop compiled for it, with the same results.
"""
import dataclasses
import os
import subprocess
import sys

import numpy as np
from numba import njit
import pytest

import dftc
from dftc.components import registry
from dftc.engine import layout as L
from dftc.engine import slots as S
from dftc.engine.build import build, initial_states
from dftc.engine.generate import loops

FAULT = [{"joint": 1, "onset": 0.3, "kind": "bias", "value": 12.0}]


def _copy(kind: str, name: str, new: str):
    c = registry.get(kind, name)
    table = f"faults.{new}" if kind == "fault" else f"components.{new}"
    return dataclasses.replace(c, name=new, table=table, builtin=False)


def _run(**changes):
    sc = dftc.load("paper_config_a").replace({"simulation.duration": 0.6, "simulation.record_every": 1,
                                               "faults": FAULT, **changes})
    return dftc.simulate(sc)


def _same(a, b):
    for name in ("q", "dq", "u", "f_a_hat", "tau_s"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


@pytest.fixture(scope="module")
def copies():
    with registry.isolated():
        registry.register(_copy("controller", "pid", "pid_user"))
        registry.register(_copy("observer", "torque_sensor", "torque_sensor_user"))
        registry.register(_copy("fault", "bias", "bias_user"))
        registry.register(_copy("observer", "local", "local_user"))     # 7 states, f, g and p weights
        yield


def test_user_copies_of_builtins_run_through_slots_bit_for_bit(copies):
    made = loops()
    assert made.slotted
    builtin = _run(**{"controller.kind": "pid", "baselines.pid.bandwidth": 25.0})
    user = _run(**{"controller.kind": "pid_user", "components.pid_user.bandwidth": 25.0})
    _same(builtin, user)
    assert np.abs(builtin.u).max() > 1.0        # a run that did something
    builtin = _run(**{"observer.level": "torque_sensor", "observer.bandwidth": 80.0})
    user = _run(**{"observer.level": "torque_sensor_user", "components.torque_sensor_user.bandwidth": 80.0})
    _same(builtin, user)        # the user observer runs the built-in local one beside itself, as torque_sensor does
    after = builtin.t > 0.4
    assert np.median(np.abs(builtin.f_a_hat[after, 0] - 12.0)) < 1.0       # it estimates the fault
    builtin = _run()
    user = _run(faults=[{**FAULT[0], "kind": "bias_user"}])
    _same(builtin, user)
    # the DSMO as a user's, beside the built-in dftc: its weights at the end of the state row, dftc's
    # after a weight start moved by the user states (the paper's scheme, which learns every network)
    sc = dftc.load("paper_config_a")
    local = registry.get("observer", "local")
    given = {f"components.local_user.{p.name}": sc.observer[p.name] for p in local.params}
    builtin = _run(**{"controller.kind": "dftc"})
    user = _run(**{"controller.kind": "dftc", "observer.level": "local_user", **given})
    _same(builtin, user)
    for name in ("x1_hat", "delta_hat", "s_p"):
        np.testing.assert_array_equal(builtin.signals[name], user.signals[name], err_msg=name)
    assert np.abs(builtin.signals["s_p"]).max() > 0.0


def test_the_cached_loop_does_not_depend_on_the_user_components(copies):
    with_users = loops()
    with registry.isolated():
        for kind in ("controller", "observer", "fault"):
            for c in registry.components(kind):
                if not c.builtin:
                    registry.unregister(kind, c.name)
        alone = loops()
        assert alone.key != with_users.key
        assert alone.source == with_users.source          # one dispatch, one cache entry, for every user set
        assert alone.slotted and len(alone.fault_slots) == S.SLOTS and len(alone.functions) == 3 * S.SLOTS


def test_blocks_and_runs_place_each_user_component(copies):
    made = loops()
    b = build(dftc.load("paper_config_a"))
    sizes = b.networks.sizes
    sl = made.slots(sizes)
    lay = made.layout
    names = registry.names("observer")
    users = [c.name for c in registry.components("observer") if not c.builtin]
    assert users == ["torque_sensor_user", "local_user"]
    # the user blocks follow every built-in one: parameters after the built-ins', states after theirs, and
    # the weights after all the built-ins' weights, local_user's f, g and p_observer last in the row
    p0, p1, s0, s1, w0, w1 = sl.blocks[1]
    assert p1 - p0 == len(registry.get("observer", "local").columns) and s1 - s0 == 7
    assert w1 == initial_states(b).shape[1] and w1 - w0 == sizes["f"] + sizes["g"] + sizes["p_observer"]
    assert sl.blocks[0][0] >= L.N_PARAMS and sl.blocks[0][4] == sl.blocks[0][5]      # torque_sensor: no weights
    assert tuple(sl.blocks[S.SLOTS][:2]) == lay.params["controller", "pid_user"]
    code = names.index("torque_sensor_user")
    assert code == len([c for c in registry.components("observer") if c.builtin])
    assert list(np.flatnonzero(sl.runs[code])) == sorted([code, names.index("local")])
    assert list(np.flatnonzero(sl.runs[code + 1])) == [code + 1]
    assert sl.runs.shape == (code + S.SLOTS, code + S.SLOTS) and sl.weight_start == lay.weight_start
    # torque_sensor has no update: its place holds NONE and is never called; the unused places too
    assert sl.functions[S.UPDATE] == S.NONE and sl.functions[S.UPDATE + 1] != S.NONE
    assert list(sl.functions[S.UPDATE + 2:S.CONTROL]) == [S.NONE] * (S.SLOTS - 2)
    assert list(sl.functions[S.CONTROL + 1:]) == [S.NONE] * (S.SLOTS - 1)


_MORE = """
import dataclasses, sys
import numpy as np
import dftc
from dftc.components import registry
from dftc.engine import slots as S
from dftc.engine.build import build, initial_states
from dftc.engine.generate import loops
pid = registry.get("controller", "pid")
for k in range(S.SLOTS + 1):
    registry.register(dataclasses.replace(pid, name=f"pid_{k}", table=f"components.pid_{k}", builtin=False))
assert not loops().slotted
sc = dftc.load("paper_config_a").replace({"simulation.duration": 0.05, "faults": [], "simulation.record_every": 1})
a = dftc.simulate(sc.replace({"controller.kind": "pid", "baselines.pid.bandwidth": 25.0}))
b = dftc.simulate(sc.replace({"controller.kind": f"pid_{S.SLOTS}", f"components.pid_{S.SLOTS}.bandwidth": 25.0}))
assert np.array_equal(a.u, b.u) and np.array_equal(a.q, b.q) and np.abs(a.u).max() > 1.0
print("same")
"""


def test_more_user_components_than_slots_are_inlined_with_the_same_results():
    """Run without compiling (NUMBA_DISABLE_JIT): the fallback's dispatch, checked as Python."""
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = subprocess.run([sys.executable, "-c", _MORE], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0 and out.stdout.strip() == "same", out.stderr[-2000:]


@njit(cache=True, inline="always")
def _raising_step(p, x, w, s, m, b, Ts):
    if x[0] > 0.2:
        raise ValueError("a law that gives up")
    x[0] += Ts
    return p[0] * (s.qd - s.q) + p[1] * (s.dqd - s.dq)


@njit(cache=True, inline="always")
def _observer_step(p, x, w, s, m, b, Ts):
    return 0.0


@njit(cache=True, inline="always")
def _raising_update(p, x, w, s, m, b, u, Ts):
    x[0] += Ts
    if x[0] > 0.25:
        raise ValueError("an update that gives up")


def test_a_user_step_that_raises_stops_the_run_there_and_says_how_to_see_why():
    with registry.isolated():
        registry.register(dftc.Component(name="pd_raising", kind="controller", step=_raising_step, columns=("kp", "kd"),
                                         states=("t",), params=(dftc.Param("kp", 400.0, "kp"),
                                                                dftc.Param("kd", 40.0, "kd")), doc="a PD"))
        registry.register(dftc.Component(name="obs_raising", kind="observer", step=_observer_step,
                                         update=_raising_update, states=("t",), doc="an observer"))
        tr = _run(**{"controller.kind": "pd_raising"})
        assert not tr.completed
        assert abs(tr.t[-1] - 0.2) <= 2e-4           # stopped at the sample its step raised, samples kept
        assert "its torque command is not finite" in tr.message and "user component pd_raising" in tr.message
        assert "dftc --debug" in tr.message
        tr = _run(**{"observer.level": "obs_raising", "controller.kind": "pid"})
        assert not tr.completed and abs(tr.t[-1] - 0.25) <= 2e-4
        assert "user component obs_raising" in tr.message
