"""One joint module's step (observer + controller), as a module's processor would run it.

The signals of joint 1 recorded in a configuration A run (q, dq and its reference) are replayed
through ``joint_step``: compiled, inside one numba loop (``joint_step_us_compiled``), and through
the public Python API ``JointModule.step`` (``joint_step_us_python``). Because a module sees only
its own signals, the replay must reproduce the recorded torque exactly (``max_abs_u_difference``).
"""
from __future__ import annotations

import time

import numpy as np
from numba import njit

from dftc.io import scenario
from dftc.engine import sim
from dftc.engine.generate import loops, specialize
from dftc.engine.inputs import JointInputs
from dftc.engine.joint import bases_of, joint_step  # noqa: F401  (what _replay calls)
from dftc.engine.joint_module import JointModule
from dftc.engine.trajectory import reference
from window import repeat_within


@njit(cache=True, _nrt=False)      # as in the engine's loop (engine/loop.py): no reference counting
def _replay(p, x, q, dq, qd, dqd, ddqd, networks, scratch, Ts, u, sl):
    u_then = 0.0           # the command held while each sample was measured (no sensor delay)
    bases = bases_of(networks, scratch)
    for k in range(q.shape[0]):
        u[k] = joint_step(p, x, JointInputs(q[k], dq[k], qd[k], dqd[k], ddqd[k], 0.0, 0.0, 0.0, u_then, np.nan),
                          networks, bases, Ts, sl)
        u_then = u[k]


def signals(duration: float = 2.0, joint: int = 0):
    """Recorded local signals of one joint of configuration A, with the reference at each sample."""
    sc = scenario.shipped("paper_config_a").replace({"simulation.duration": duration, "faults": []})
    tr = sim.simulate(sc)
    b = sim.build(sc)
    terms, counts, offsets = b.trajectory
    ref = np.array([reference(terms, counts, offsets, joint, t) for t in tr.t])
    return b, tr, (np.ascontiguousarray(tr.q[:, joint]), np.ascontiguousarray(tr.dq[:, joint]),
                   np.ascontiguousarray(ref[:, 0]), np.ascontiguousarray(ref[:, 1]),
                   np.ascontiguousarray(ref[:, 2]))


def measure(duration: float = 2.0, joint: int = 0, repeat: int = 3, seconds: float = 0.0) -> dict:
    """The compiled replay's best of ``repeat`` calls and of as many as ``seconds`` of wall time hold
    (benchmarks/window.py); ``JointModule.step``'s best of ``repeat``."""
    b, tr, (q, dq, qd, dqd, ddqd) = signals(duration, joint)
    Ts = b.scenario.simulation["control_period"]
    nets = b.networks
    arrays = nets.arrays()
    u = np.zeros_like(q)
    replay = specialize(_replay)         # over the registered components' joint_step

    def one():
        x = sim.initial_states(b)[joint].copy()
        t0 = time.perf_counter()
        replay(b.params[joint], x, q, dq, qd, dqd, ddqd, arrays, np.zeros(nets.scratch_width), Ts, u,
               loops().slots(nets.sizes))
        return time.perf_counter() - t0
    one()                                # compiles or loads from the cache
    best_c = min(repeat_within(one, seconds, at_least=repeat))
    diff_c = float(np.max(np.abs(u - tr.u[:, joint])))
    n_py = min(len(q), 20000)
    best_p = np.inf
    for _ in range(repeat):
        jm = JointModule(b.params[joint], nets, Ts)
        jm.reset(q[0], dq[0])
        up = np.zeros(n_py)
        t0 = time.perf_counter()
        for k in range(n_py):
            up[k] = jm.step(q[k], dq[k], qd[k], dqd[k], ddqd[k])
        best_p = min(best_p, time.perf_counter() - t0)
    diff_p = float(np.max(np.abs(up - tr.u[:n_py, joint])))
    return {"joint_step_us_compiled": best_c / len(q) * 1e6, "joint_step_us_python": best_p / n_py * 1e6,
            "replayed_samples": int(len(q)), "max_abs_u_difference_compiled": diff_c,
            "max_abs_u_difference_python": diff_p}


if __name__ == "__main__":
    import json
    import sys
    if "--json" in sys.argv:
        print(json.dumps(measure(repeat=7, seconds=4.0)))
    else:
        for k, v in measure().items():
            print(k, v)
