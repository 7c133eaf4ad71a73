"""The timed parts of the loop: a numba loop per part over recorded inputs, and ``compiled``, which
compiles one as run_loop is compiled and wraps it in an entry that calls it on borrowed inputs."""
from __future__ import annotations


import numpy as np
from numba import njit

from dftc.components import registry
from dftc.components.faults import add_fault_torques
from dftc.components.local_model import f_nominal
from dftc.components.signals import JointSignals
from dftc.engine import hardware as H
from dftc.engine import layout as L
from dftc.engine import loop as engine_loop
from dftc.engine.borrow import borrowed
from dftc.engine.generate import recompile, loops
from dftc.engine.inputs import JointInputs
from dftc.engine.joint import bases_of, fill_bases, joint_step
from dftc.engine.loop import _FINITE_MAX, _record, _record_sensed
from dftc.engine.trajectory import reference
from dftc.robot.plant import accelerations, plant_friction


# ---------------------------------------------------------------------------------------------
# The timed parts: each a numba loop over recorded inputs, ``passes`` times over them, compiled as
# run_loop is (its options) and called as run_loop is, on borrowed inputs (_entry). Nothing in
# them allocates: their work vectors are rows of ``vec``.
# ---------------------------------------------------------------------------------------------

@njit
def _stage_loop(cf, chain, work, friction, q, dq, tau, vec, passes):
    N, n = q.shape
    qv, dqv, tv, ddq = vec[0], vec[1], vec[2], vec[3]
    acc = 0.0
    for _ in range(passes):
        for k in range(N):
            for i in range(n):
                qv[i] = q[k, i]
                dqv[i] = dq[k, i]
                tv[i] = tau[k, i]
            accelerations(cf, chain, work, friction, qv, dqv, tv, ddq)
            acc += ddq[0]
    return acc


@njit
def _friction_loop(friction, q, dq, passes):
    N, n = q.shape
    acc = 0.0
    for _ in range(passes):
        for k in range(N):
            for i in range(n):
                acc += plant_friction(friction[i], q[k, i], dq[k, i])
    return acc


@njit
def _faults_loop(faults, steps, t, q, dq, tau, vec, passes):
    N, n = q.shape
    qv, dqv, tv = vec[0], vec[1], vec[2]
    acc = 0.0
    for _ in range(passes):
        for k in range(N):
            for i in range(n):
                qv[i] = q[k, i]
                dqv[i] = dq[k, i]
                tv[i] = tau[k, i]
            add_fault_torques(faults, steps[k], t[k], qv, dqv, tv)
            acc += tv[0]
    return acc


@njit
def _references_loop(terms, counts, offsets, t, out, passes):
    for _ in range(passes):
        for k in range(t.shape[0]):
            for i in range(out.shape[1]):
                out[k, i, 0], out[k, i, 1], out[k, i, 2] = reference(terms, counts, offsets, i, t[k])
    return out[0, 0, 0]


@njit
def _local_model_loop(p, networks, scratch, q, dq, model, passes):
    """The RBF bases and, with ``model``, f_i."""
    b = bases_of(networks, scratch)
    m = p[L.MODEL_START:L.MODEL_END]
    acc = 0.0
    for _ in range(passes):
        for k in range(q.shape[0]):
            fill_bases(networks, b, q[k], dq[k])
            acc += b.sig_f[0]
            if model:
                acc += f_nominal(m, q[k], dq[k])
    return acc


@njit
def _observer_step(p, x, w, s, m, b, Ts):
    """Replaced by a component's step (``_compile``)."""
    raise RuntimeError("bench_parts: a component step is compiled in by _compile()")


_observer_update = _controller_step = _timed = _observer_step


@njit(inline="always")
def _no_update(p, x, w, s, m, b, u, Ts):
    pass


@njit
def _observer_loop(p, x, networks, scratch, q, dq, qd, dqd, ddqd, u, blocks, Ts, passes):
    """The RBF bases, f_i and one observer's estimate and update, called as the module's dispatch
    calls them (its blocks of the rows); the update sees the recorded command."""
    p0, p1, s0, s1, w0, w1 = blocks
    b = bases_of(networks, scratch)
    m = p[L.MODEL_START:L.MODEL_END]
    acc = 0.0
    for _ in range(passes):
        u_then = 0.0
        for k in range(q.shape[0]):
            fill_bases(networks, b, q[k], dq[k])
            f_nom = f_nominal(m, q[k], dq[k])
            s = JointSignals(q[k], dq[k], qd[k], dqd[k], ddqd[k], np.nan, 0.0, u_then, x[L.FA_HAT], np.nan, f_nom)
            fa = _observer_step(p[p0:p1], x[s0:s1], x[w0:w1], s, m, b, Ts)
            _observer_update(p[p0:p1], x[s0:s1], x[w0:w1], s, m, b, u[k], Ts)
            x[L.FA_HAT] = fa
            u_then = u[k]
            acc += fa
    return acc


@njit
def _controller_loop(p, x, networks, scratch, q, dq, qd, dqd, ddqd, u, fa_hat, blocks, Ts, passes):
    """The RBF bases, f_i and the controller's step with the recorded fault estimate."""
    p0, p1, s0, s1, w0, w1 = blocks
    b = bases_of(networks, scratch)
    m = p[L.MODEL_START:L.MODEL_END]
    acc = 0.0
    for _ in range(passes):
        u_then = 0.0
        for k in range(q.shape[0]):
            fill_bases(networks, b, q[k], dq[k])
            f_nom = f_nominal(m, q[k], dq[k])
            s = JointSignals(q[k], dq[k], qd[k], dqd[k], ddqd[k], np.nan, 0.0, u_then, x[L.FA_HAT], fa_hat[k], f_nom)
            acc += _controller_step(p[p0:p1], x[s0:s1], x[w0:w1], s, m, b, Ts)
            u_then = u[k]
    return acc


@njit
def _joint_step_loop(p, x, networks, scratch, q, dq, qd, dqd, ddqd, Ts, passes, sl):
    b = bases_of(networks, scratch)
    acc = 0.0
    for _ in range(passes):
        u = 0.0
        for k in range(q.shape[0]):
            u = joint_step(p, x, JointInputs(q[k], dq[k], qd[k], dqd[k], ddqd[k], np.nan, 0.0, 0.0, u, np.nan),
                           networks, b, Ts, sl)
            acc += u
    return acc


@njit
def _record_loop(local, jp, js, t, q, dq, fixed, vec, rec_t, rec, passes):
    """_record and _record_sensed of every sample into its own slot (as the loop fills the record);
    q, dq of the sample, the other signals those of the first."""
    N, n = q.shape
    qv, dqv = vec[0], vec[1]
    qd, u, held, tau, net, ddq, tau_s = fixed
    for _ in range(passes):
        for k in range(N):
            for i in range(n):
                qv[i] = q[k, i]
                dqv[i] = dq[k, i]
            _record(local, jp, js, qv, dqv, qd, u, held, tau, net, ddq, rec, k)
            _record_sensed(qv, dqv, tau_s, tau_s, held, rec, k)
            rec_t[k] = t[k]
    return rec[0, N - 1, 0]


@njit
def _sensors_loop(hw, key, Ts, q, dq, tau, torque, state, hist, cmd, vec, passes):
    """hardware.sense and paired_commands of every sample, as the loop calls them with its sensors on."""
    N, n = q.shape
    qv, dqv, tv, qm, dqm, taum, u_then, u_next = vec[0], vec[1], vec[2], vec[3], vec[4], vec[5], vec[6], vec[7]
    acc = 0.0
    for _ in range(passes):
        for k in range(N):
            for i in range(n):
                qv[i] = q[k, i]
                dqv[i] = dq[k, i]
                tv[i] = tau[k, i]
            H.sense(hw, key, k, Ts, qv, dqv, tv, torque, state, hist, qm, dqm, taum)
            H.paired_commands(hw, cmd, k, tv, u_then, u_next)
            acc += qm[0] + dqm[0] + taum[0]
    return acc


@njit
def _integrator_loop(u, fa_hat, ddq, dt, ctrl_every, rec_every, div_limit, vec, cmd, passes):
    """The loop's own work around its parts, as engine/loop.py run_loop does it: at each sample
    the modules' inputs copied, their commands (the recorded ones) checked and kept, the record
    decision; at each step the held torque copied into each stage, the RK4 combinations and the
    divergence check. Each stage's acceleration is the recorded one of its step."""
    N, n = ddq.shape
    (q, dq, qs, dqs, k1v, k2q, k2v, k3q, k3v, k4q, k4v, tau, held, qm, dqm, taum, u_then, u_next,
     uk) = (vec[0], vec[1], vec[2], vec[3], vec[4], vec[5], vec[6], vec[7], vec[8], vec[9], vec[10], vec[11],
            vec[12], vec[13], vec[14], vec[15], vec[16], vec[17], vec[18])
    width = cmd.shape[1]
    done = 0
    for _ in range(passes):
        sample = 0
        n_rec = 0
        for i in range(n):
            q[i] = 0.0
            dq[i] = 0.0
        for k in range(N):
            record = False
            if k % ctrl_every == 0:
                for i in range(n):
                    qm[i] = q[i]
                    dqm[i] = dq[i]
                    taum[i] = np.nan
                    u_then[i] = uk[i]
                    u_next[i] = np.nan
                for i in range(n):
                    uk[i] = u[k, i]
                for i in range(n):
                    if not abs(uk[i]) <= _FINITE_MAX or not abs(fa_hat[k, i]) <= _FINITE_MAX:
                        return -1.0
                for i in range(n):
                    cmd[i, sample % width] = uk[i]
                    if u_next[i] != u_next[i]:
                        u_next[i] = uk[i]
                for i in range(n):
                    held[i] = uk[i]
                record = sample % rec_every == 0 and n_rec < N
                sample += 1
            for i in range(n):
                tau[i] = held[i]
                k1v[i] = ddq[k, i]
            if record:
                n_rec += 1
            for i in range(n):
                qs[i] = q[i] + 0.5 * dt * dq[i]
                dqs[i] = dq[i] + 0.5 * dt * k1v[i]
            for i in range(n):
                tau[i] = held[i]
                k2v[i] = ddq[k, i] + tau[i] * 1e-30
            for i in range(n):
                k2q[i] = dqs[i]
                qs[i] = q[i] + 0.5 * dt * k2q[i]
                dqs[i] = dq[i] + 0.5 * dt * k2v[i]
            for i in range(n):
                tau[i] = held[i]
                k3v[i] = ddq[k, i] + qs[i] * 1e-30
            for i in range(n):
                k3q[i] = dqs[i]
                qs[i] = q[i] + dt * k3q[i]
                dqs[i] = dq[i] + dt * k3v[i]
            for i in range(n):
                tau[i] = held[i]
                k4v[i] = ddq[k, i] + qs[i] * 1e-30
            for i in range(n):
                k4q[i] = dqs[i]
                q[i] += dt / 6.0 * (dq[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i])
                dq[i] += dt / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i])
            for i in range(n):
                if not (abs(q[i]) <= div_limit and abs(dq[i]) <= 100.0 * div_limit):
                    return -2.0
            done += n_rec
    return q[0] + done


@njit
def _entry(args):
    """A timed loop called on borrowed inputs, as run_loop is (engine/loop.py run_borrowed)."""
    return _timed(*borrowed(args))


def _options(dispatcher) -> dict:
    options = getattr(dispatcher, "targetoptions", {})
    return {k: v for k, v in options.items() if k not in ("nopython", "boundscheck", "inline")}


def _compile(kernel, tag: str, replace: dict | None = None) -> tuple:
    """(inner, entry): ``kernel`` compiled with run_loop's options, calling the loop's own
    joint_step and fault torques (and the components in ``replace``), and the entry that calls it
    on borrowed inputs with run_borrowed's options."""
    made = loops()
    names = {"joint_step": made.joint_step, "add_fault_torques": made.add_fault_torques, **(replace or {})}
    tag = f"{tag}_{made.key}"
    py = getattr(kernel, "py_func", kernel)
    outer = made.run_loop            # run_borrowed, calling the registered set's run_loop
    run_loop = getattr(outer, "py_func", outer).__globals__.get("run_loop", engine_loop.run_loop)
    inner = recompile(kernel, {k: v for k, v in names.items() if k in py.__globals__}, tag, **_options(run_loop))
    entry = recompile(_entry, {"_timed": inner}, f"{py.__name__}_{tag}", **_options(outer))
    return inner, entry


_COMPILED: dict = {}


def compiled(kernel, tag: str = "", replace: dict | None = None) -> tuple:
    """``_compile`` once per kernel, tag and registered set."""
    key = (getattr(kernel, "py_func", kernel).__name__, tag, registry.key())
    if key not in _COMPILED:
        _COMPILED[key] = _compile(kernel, tag or "x", replace)
    return _COMPILED[key]
