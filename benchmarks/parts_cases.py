"""One arm's parts (``Case``): each part's timed loop, its arguments over the signals of a run of
the arm's scenario, how often it runs per plant step and its analytic counts."""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from dftc.components import registry
from dftc.components.faults import onset_step
from dftc.engine import arm_model, sim
from dftc.engine import hardware as H
from dftc.engine import layout as L
from dftc.engine.generate import loops
from dftc.io import scenario
from dftc.robot.plant import local_array
from parts_floor import (controller_count, faults_count, friction_total, integrator_count, local_model_count,
                         observer_count, rbf_count, recording_count, references_count, sensors_count, stage_count)
from parts_kernels import (_controller_loop, _faults_loop, _friction_loop, _integrator_loop, _joint_step_loop,
                           _local_model_loop, _no_update, _observer_loop, _record_loop, _references_loop,
                           _sensors_loop, _stage_loop, compiled)

DURATION = 3.0         # s per run
ONSET = 0.5            # s: every fault's onset, so that most of the run is after it


# ---------------------------------------------------------------------------------------------
# One arm's parts, over the signals of a run of its scenario.
# ---------------------------------------------------------------------------------------------

def arm_scenario(name: str, duration: float = DURATION, onset: float = ONSET) -> scenario.Scenario:
    """A shipped scenario, ``duration`` s long, every fault from ``onset``."""
    sc = scenario.shipped(name)
    return sc.replace({"simulation.duration": duration,
                       "faults": [{**f, "onset": onset} for f in sc.to_dict()["faults"]]})


def signals_of(tr) -> dict:
    """What the parts read of a run recorded at every control sample."""
    return {"t": np.ascontiguousarray(tr.t), "q": np.ascontiguousarray(tr.q), "dq": np.ascontiguousarray(tr.dq),
            "u": np.ascontiguousarray(tr.u), "fa_hat": np.ascontiguousarray(tr.f_a_hat),
            "held": np.ascontiguousarray(tr.u_actuator), "tau": np.ascontiguousarray(tr.u_actuator + tr.f_a)}


def _blocks(lay, c, sizes) -> np.ndarray:
    """A component's (param start, end, state start, end, weight start, end) in a module's rows."""
    names = {short: sizes[net] for net, short in L.SIZE.items()}
    at = [sum(int(t) if t.isdigit() else names[t] for t in expr.split(" + "))
          for expr in (lay.weight_offset(c.kind, c.name), lay.weight_end(c.kind, c.name))]
    return np.array([*lay.params[c.kind, c.name], *lay.states[c.kind, c.name], *at], dtype=np.int64)


@dataclass
class Part:
    """A timed part: its loop (inner, entry: ``compiled``), its arguments for ``k`` samples and
    ``passes`` passes over them, the samples it has, and the analytic counts of one call (None
    where a component's math is not counted here). A module's
    loops are cumulative: "local_model+" is the RBF bases and f_i, an "observer_<name>+" or
    "controller_<name>+" those and the component."""

    name: str
    joint: int | None
    loop: tuple
    args: object
    samples: int
    counts: Counter | None

    def run(self, k: int, passes: int):
        return self.loop[1](self.args(k, passes))


@dataclass
class Case:
    """One arm: its build, its parts and how often each runs."""

    name: str
    b: object
    sig: dict
    parts: list
    observers: list
    controller: str
    fault_fraction: float     # share of the plant steps at or after the faults' onsets
    record_every: int         # control samples per recorded sample

    @classmethod
    def of(cls, sc: scenario.Scenario, sig: dict) -> "Case":
        """``sig``: t (N,), q, dq, u, fa_hat, held, tau (N, n) at every control sample of a run of
        ``sc`` (``signals_of``), and optionally ref (N, n, 3), the references at those times."""
        b = sim.build(sc)
        n, N = b.plant.n, sig["q"].shape[0]
        dt = sc.simulation["dt"]
        Ts = dt * b.ctrl_every
        terms, counts, offsets = b.trajectory
        if "ref" not in sig:
            sig = dict(sig, ref=np.zeros((N, n, 3)))
            compiled(_references_loop)[1]((terms, counts, offsets, sig["t"], sig["ref"], 1))
        cf, chain = b.plant.compiled()
        work, friction = b.plant.workspace(), b.plant.friction

        def rows(name, k, start=0):
            return sig[name][start:start + k]

        parts = [Part("plant_stage", None, compiled(_stage_loop), lambda k, P: (
                     cf, chain, work, friction, rows("q", k), rows("dq", k), rows("tau", k), np.zeros((4, n)), P),
                     N, stage_count(b)),
                 Part("friction", None, compiled(_friction_loop), lambda k, P: (
                     friction, rows("q", k), rows("dq", k), P), N, friction_total(b))]
        onset_k = np.array([onset_step(o, dt) for o in b.faults.onset], dtype=np.int64)
        steps = np.rint(sig["t"] / dt).astype(np.int64)          # each sample's plant step
        frac = 0.0
        first = int(np.searchsorted(steps, onset_k.max())) if onset_k.size else N
        if first < N:
            frac = max(0.0, 1.0 - onset_k.max() / b.n_steps)
            parts.append(Part("faults", None, compiled(_faults_loop), lambda k, P: (
                b.faults.compiled(dt, loops().fault_slots), steps[first:first + k], rows("t", k, first), rows("q", k, first),
                rows("dq", k, first), rows("u", k, first), np.zeros((3, n)), P), N - first, faults_count(b)))
        parts.append(Part("references", None, compiled(_references_loop), lambda k, P: (
            terms, counts, offsets, rows("t", k), np.zeros((min(k, N), n, 3)), P), N, references_count(b)))
        lay, sizes = loops().layout, b.networks.sizes
        nets, width = b.networks.arrays(), b.networks.scratch_width
        x0 = sim.initial_states(b)
        obs = registry.get("observer", sc.observer["level"])
        running = [registry.get("observer", o) for o in obs.beside] + [obs]
        ctrl = registry.get("controller", sc.controller["kind"])
        obs_loops = [compiled(_observer_loop, c.name, {"_observer_step": c.step,
                                                       "_observer_update": c.update or _no_update}) for c in running]
        ctrl_loop = compiled(_controller_loop, ctrl.name, {"_controller_step": ctrl.step})
        for i in range(n):
            p = b.params[i]
            col = {name: np.ascontiguousarray(sig[name][:, i]) for name in ("q", "dq", "u", "fa_hat")}
            for j, name in enumerate(("qd", "dqd", "ddqd")):
                col[name] = np.ascontiguousarray(sig["ref"][:, i, j])

            def signals(k, names, col=col):
                return tuple(col[name][:k] for name in names)

            base = rbf_count(b) + local_model_count(b, i)
            for name, model, c in (("rbf", False, rbf_count(b)), ("local_model+", True, base)):
                parts.append(Part(name, i, compiled(_local_model_loop), lambda k, P, s=signals, p=p, model=model: (
                    p, nets, np.zeros(width), *s(k, ("q", "dq")), model, P), N, c))
            whole = base
            for c, loop in zip(running, obs_loops):
                oc = observer_count(b, c)
                whole = None if oc is None or whole is None else whole + oc
                parts.append(Part(f"observer_{c.name}+", i, loop, lambda k, P, s=signals, p=p, c=c, i=i: (
                    p, x0[i].copy(), nets, np.zeros(width), *s(k, ("q", "dq", "qd", "dqd", "ddqd", "u")),
                    _blocks(lay, c, sizes), Ts, P), N, None if oc is None else base + oc))
            cc = controller_count(b, ctrl, i)
            whole = None if cc is None or whole is None else whole + cc
            parts.append(Part(f"controller_{ctrl.name}+", i, ctrl_loop, lambda k, P, s=signals, p=p, i=i: (
                p, x0[i].copy(), nets, np.zeros(width), *s(k, ("q", "dq", "qd", "dqd", "ddqd", "u", "fa_hat")),
                _blocks(lay, ctrl, sizes), Ts, P), N, None if cc is None else base + cc))
            parts.append(Part("joint_step", i, compiled(_joint_step_loop), lambda k, P, s=signals, p=p, i=i: (
                p, x0[i].copy(), nets, np.zeros(width), *s(k, ("q", "dq", "qd", "dqd", "ddqd")), Ts, P,
                loops().slots(sizes)), N, whole))
        local = local_array(b.local)
        fixed = tuple(np.ascontiguousarray(sig[k][0]) for k in ("u", "u", "held", "tau", "tau", "u")) + (
            np.full(n, np.nan),)
        parts.append(Part("recording", None, compiled(_record_loop), lambda k, P: (
            local, b.params, x0, rows("t", k), rows("q", k), rows("dq", k), fixed, np.zeros((2, n)),
            np.zeros(min(k, N)), np.zeros((19, min(k, N), n)), P), N, recording_count(b)))
        real = sc.replace("preset", "realistic")
        hw = arm_model.hardware_rows(real, n)
        depth = int(hw[:, H.H_DELAY].max()) + 1
        parts.append(Part("sensors_realistic", None, compiled(_sensors_loop), lambda k, P: (
            hw, b.key, real.simulation["control_period"], rows("q", k), rows("dq", k), rows("tau", k), True,
            np.zeros((n, 3)), np.zeros((3, n, depth)), np.zeros((n, depth + 1)), np.zeros((8, n)), P),
            N, sensors_count(hw, True)))
        div = sc.simulation["divergence_limit"]
        ddq = np.gradient(sig["dq"], Ts, axis=0) if N > 1 else np.zeros((N, n))
        parts.append(Part("integrator", None, compiled(_integrator_loop), lambda k, P: (
            rows("u", k), rows("fa_hat", k), ddq[:k], dt, b.ctrl_every, sim.record_every(sc), div,
            np.zeros((19, n)), np.zeros((n, 2)), P), N, integrator_count(n)))
        return cls(sc.name, b, sig, parts, [c.name for c in running], ctrl.name, frac, sim.record_every(sc))

