"""The compiled closed loop: plant (RK4, torque held) + one JointModule per joint.

One function runs the whole time loop in numba. Each controller sample calls
``joint_step`` once per joint with that joint's own signals, parameter row and
state row; the plant is integrated between samples with the torque held
(zero-order hold), the actuator faults evaluated at every RK4 stage of the steps
from their onset step on (faults.onset_step).

Beyond each joint's own signals the loop supplies only what the scenario's observer level and
controller ask for: the sensed output torque of each module (observer level torque_sensor:
tau_s = u + f_a - F - J ddq at the end of the last step), the centralized model-based estimate, momentum
residual or computed torque (engine/central.py), which need the whole arm's state and model, and at
level truth the plant's own fault torque at the sample (``true_fault_torques``, D26).

The plant is the truth; the modules' parameter rows and the centralized unit use the nominal
model (engine/arm_model.py). Each module reads its joint through its sensors and acts through its
actuator (engine/hardware.py). A fault acts on what the actuator delivers; the recorded f_a is
the fault's torque alone, the delivered torque minus what the healthy actuator would deliver
(u_actuator, recorded too); delivered minus commanded is f_a + u_actuator - u.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from dftc.engine import layout as L
from dftc.engine.borrow import borrowed
from dftc.components.faults import add_fault_torques
from dftc.engine.inputs import JointInputs
from dftc.engine.joint import bases_of, joint_step
from ..robot.plant import accelerations
from dftc.engine.trajectory import reference
from . import central
from . import hardware as H
from . import tally as T

# row of each recorded signal in the record array (same order as trace.SIGNALS)
R_Q, R_QD, R_DQ, R_U, R_FA, R_FAHAT, R_Z, R_X1, R_X2, R_DELTA, R_GHAT, R_E2, R_SP, R_SV = range(14)
R_QM, R_DQM, R_TAUS, R_TAUM, R_UA = range(14, 19)
N_RECORDED = 19

# how a run ended (run_loop's status): completed, or stopped at the first non-finite or
# out-of-bound value it met, on the joint it returns
OK = 0
DIVERGED = 1          # q or dq beyond the divergence limit, or not finite, after a plant step
BAD_COMMAND = 2       # a module's torque command u is not finite at a sample
BAD_ESTIMATE = 3      # a module's fault estimate f_a_hat is not finite at a sample
_FINITE_MAX = 1.7976931348623157e308   # the largest float: |x| <= it is false for inf and NaN


@njit(cache=True, inline="always")
def _derivative(plant_cf, plant_chain, work, friction, faults, step, t, q, dq, u, tau, ddq):
    for i in range(q.shape[0]):
        tau[i] = u[i]
    add_fault_torques(faults, step, t, q, dq, tau)
    accelerations(plant_cf, plant_chain, work, friction, q, dq, tau, ddq)


@njit(cache=True, error_model="numpy")
def sensed_torques(plant_cf, plant_chain, work, friction, faults, step, t, q, dq, u, tau, armature, ddq, tau_s):
    """What each module's output-torque sensor reads with the torque of plant step ``step`` acting:
    tau_s = u + f_a - F(q, dq) - J ddq, the torque the rotor and gear pass on to the link (D16).
    Not inlined: it runs once per sample, and one more copy of the plant would only cost compile time."""
    _derivative(plant_cf, plant_chain, work, friction, faults, step, t, q, dq, u, tau, ddq)
    n = q.shape[0]
    for i in range(n):
        tau_s[i] = work[work.shape[0] - n + i] - armature[i] * ddq[i]


@njit(cache=True, error_model="numpy")
def true_fault_torques(faults, step, t, q, dq, held, tau, f_true):
    """What observer level truth is handed (D26): the fault torque of plant step ``step`` (the one
    that ends at the sample) at time t and the true state, on the torque ``held`` over that step:
    f_true = (held + faults) - held, as the recorded f_a is taken (``_record``)."""
    for i in range(q.shape[0]):
        tau[i] = held[i]
    add_fault_torques(faults, step, t, q, dq, tau)
    for i in range(q.shape[0]):
        f_true[i] = tau[i] - held[i]


@njit(cache=True, error_model="numpy", nogil=True, _nrt=False)
def run_loop(arm, model, faults, traj, modules, grid, record, tally, arena, stack):
    """Run grid.n_steps plant steps of size grid.dt; returns (n_recorded, steps_done, status, bad_joint).

    Nothing is raised on non-finite or absurd values (IEEE arithmetic, error_model numpy; the
    plant gives NaN accelerations where it has none). The run stops at the first of: a module's
    command u or fault estimate not finite at a sample (status BAD_COMMAND / BAD_ESTIMATE, before
    that sample is recorded, steps_done = the sample's step), or q, dq beyond the divergence
    limit or not finite after a plant step (DIVERGED, steps_done includes that step). The
    samples recorded before it are kept; where the record has room, the slot after them holds
    the state it stopped in (see ``_stopped``), outside the n_recorded samples. In a run that
    skips samples (tally.spec ACTIVE) every sample a record of every sample would keep goes into ``tally`` (engine/tally.py; ``stack`` its
    settling stacks). ``arena`` holds the loop's work arrays (``_arena_size`` entries).

    The inputs are the records of engine/inputs.py: ``arm`` the plant (the truth), ``model`` the
    modules' nominal model, ``faults`` FaultTable.compiled(dt), ``traj`` = (terms, counts, offsets),
    ``modules`` the parameter and state rows of every joint module with their RBF layouts, their
    sensors and actuators (engine/hardware.py; rows of zeros: ideal) and the noise key (seed, run),
    ``grid`` the time grid and ``record`` the buffers (19, N, n) it fills. The plant's chain arrays
    and ``arm.local`` are this run's own: a pick-up changes them in place.
    """
    plant_cf, plant_chain, work, friction, local, pickup = arm
    model_cf, model_chain, model_friction = model
    jp, js, networks, hw, key, sl = modules
    q0, dq0, dt, n_steps, ctrl_every, rec_every, div_limit = grid
    rec_t, rec = record
    terms, counts, offsets = traj
    fq, fdq, bf, cg, bg, cpo, bpo, cpc, bpc, g_on_f_axis = networks
    n = q0.shape[0]
    Ts = dt * ctrl_every
    depth = _depth(hw)
    at = _N_VECTORS * n        # the work arrays, carved from ``arena`` (see _arena_size)
    scratch = arena[at:at + _scratch_size(networks)]
    at += scratch.shape[0]
    bases = bases_of(networks, scratch)       # the modules' RBF work rows, one set shared in turn
    (q, dq, u, qd_now, tau, qs, dqs, k1v, k2q, k2v, k3q, k3v, k4q, k4v, armature, qm, dqm, taum, u_then, u_next,
     command, act, held, tau_s, ddq_s, f_model, u_ct, dqd_now, ddqd_now, a0, col, a_prev, dq_prev,
     res, mo_int, beta_prev) = _vectors(arena, n)
    sensor_state = arena[at:at + 3 * n].reshape((n, 3))
    at += 3 * n
    hist = arena[at:at + 3 * n * depth].reshape((3, n, depth))
    at += 3 * n * depth
    cmd = arena[at:at + n * (depth + 1)].reshape((n, depth + 1))   # each module's last commands, to pair with its lagging sensors
    at += n * (depth + 1)
    cw = (a0, col, a_prev, dq_prev, res, arena[at:at + n * n].reshape((n, n)),
          arena[at + n * n:at + 2 * n * n].reshape((n, n)), arena[at + 2 * n * n:at + 3 * n * n].reshape((n, n)))
    if at + 3 * n * n != arena.shape[0]:       # run_borrowed allocates _arena_size: the two must agree
        raise ValueError("run_loop: the arena does not match the arrays carved from it (_arena_size)")
    arena[:] = 0.0
    for i in range(n):
        q[i] = q0[i]
        dq[i] = dq0[i]
    # what the observer levels and controllers need beyond each joint's own signals
    sense = False      # some module reads its output torque sensor
    model_based = False     # the centralized observer runs
    momentum = False   # the centralized momentum observer runs
    truth = False      # the modules are handed the true fault torque
    central_ctrl = False  # centralized computed torque
    for i in range(n):
        sense = sense or jp[i, L.NEEDS_TAU] != 0.0
        model_based = model_based or jp[i, L.GIVEN_FAULT] == L.GIVEN_MODEL
        momentum = momentum or jp[i, L.GIVEN_FAULT] == L.GIVEN_MOMENTUM
        truth = truth or jp[i, L.GIVEN_FAULT] == L.GIVEN_TRUTH
        central_ctrl = central_ctrl or jp[i, L.GIVEN_TORQUE] != 0.0
    _armature(plant_chain, armature)   # the plant's rotor inertias, on the motor side of each sensor
    # the modules' hardware: imperfect sensors, actuators with a torque loop (rows of zeros: ideal)
    sensors_on = False
    actuators_on = False
    for i in range(n):
        for c in range(hw.shape[1]):
            if c == H.H_ACT_KEEP or c == H.H_ACT_MEAN or c == H.H_U_RES:
                actuators_on = actuators_on or hw[i, c] != 0.0
            else:
                sensors_on = sensors_on or hw[i, c] != 0.0
    # qm, dqm, taum: what each module senses of its joint; command: what the actuators are given
    # (the commands at their resolution); act: the torque loops' states; held: the torque the
    # actuators deliver over the step, before any fault
    if not sense:
        tau_s[:] = np.nan     # recorded as not measured
    n_rec = 0
    sample = 0
    tallying = tally.spec[T.ACTIVE] != 0.0
    for k in range(n_steps):
        t = k * dt
        record = sampled = False
        if k == pickup[0]:
            _pick_up(plant_chain, local, pickup)
        if k % ctrl_every == 0:
            for i in range(n):
                qd_now[i], dqd_now[i], ddqd_now[i] = reference(terms, counts, offsets, i, t)
            if sense:    # the sensors read at the end of the last step, before the new command acts
                sensed_torques(plant_cf, plant_chain, work, friction, faults, k - 1, t, q, dq, held, tau,
                               armature, ddq_s, tau_s)
            if sensors_on:
                H.sense(hw, key, sample, Ts, q, dq, tau_s, sense, sensor_state, hist, qm, dqm, taum)
                H.paired_commands(hw, cmd, sample, u, u_then, u_next)
            else:
                for i in range(n):
                    qm[i] = q[i]
                    dqm[i] = dq[i]
                    taum[i] = tau_s[i]
                    u_then[i] = u[i]
                    u_next[i] = np.nan
            if model_based or central_ctrl or momentum:
                central.before_modules(model_cf, model_chain, work, model_friction, jp, qm, dqm, u_then, qd_now,
                                       dqd_now, ddqd_now, Ts, sample == 0, model_based, central_ctrl, cw, tau,
                                       f_model, u_ct)
            if momentum:
                central.momentum_residual(model_cf, model_chain, work, jp, qm, dqm, u_then, Ts, sample == 0, cw,
                                          (mo_int, beta_prev), f_model)
            if truth:       # the fault torque at the sample, of the step that ends there, on its torque
                true_fault_torques(faults, k - 1, t, q, dq, held, tau, f_model)
            for i in range(n):                     # each joint module, on its own signals
                u[i] = joint_step(jp[i], js[i], JointInputs(qm[i], dqm[i], qd_now[i], dqd_now[i], ddqd_now[i],
                                                            taum[i], f_model[i], u_ct[i], u_then[i], u_next[i]),
                                  networks, bases, Ts, sl)
            for i in range(n):                     # what the modules issued must be numbers
                if not abs(u[i]) <= _FINITE_MAX:
                    _stopped(js, q, dq, qd_now, u, held, tau, False, t, rec_t, rec, n_rec)
                    return n_rec, k, BAD_COMMAND, i
                if not abs(js[i, L.FA_HAT]) <= _FINITE_MAX:
                    _stopped(js, q, dq, qd_now, u, held, tau, False, t, rec_t, rec, n_rec)
                    return n_rec, k, BAD_ESTIMATE, i
            for i in range(n):
                cmd[i, sample % cmd.shape[1]] = u[i]
                if u_next[i] != u_next[i]:
                    u_next[i] = u[i]
            if model_based:
                central.after_modules(cw, u_next, dqm)
            if actuators_on:
                H.commands(hw, u, command)
            else:
                for i in range(n):
                    held[i] = u[i]
            record = sample % rec_every == 0 and n_rec < rec_t.shape[0]
            sampled = True
            sample += 1
        if actuators_on:
            H.actuate(hw, command, act, held)
        # RK4 with the torque held over the step; stage 1 is also what a recorded sample needs
        _derivative(plant_cf, plant_chain, work, friction, faults, k, t, q, dq, held, tau, k1v)
        if record:
            _record(local, jp, js, q, dq, qd_now, u, held, tau, work[work.shape[0] - n:], k1v, rec, n_rec)
            _record_sensed(qm, dqm, tau_s, taum, held, rec, n_rec)
            rec_t[n_rec] = t
            n_rec += 1
        if sampled and tallying:       # recorded or not; a recorded sample's coupling is read back
            T.sample(tally, stack, t, k, jp, js, local, q, qd_now, u, held, tau, work[work.shape[0] - n:], k1v,
                     rec[R_Z], n_rec - 1 if record else -1)
        for i in range(n):
            qs[i] = q[i] + 0.5 * dt * dq[i]
            dqs[i] = dq[i] + 0.5 * dt * k1v[i]
        _derivative(plant_cf, plant_chain, work, friction, faults, k, t + 0.5 * dt, qs, dqs, held, tau, k2v)
        for i in range(n):
            k2q[i] = dqs[i]
            qs[i] = q[i] + 0.5 * dt * k2q[i]
            dqs[i] = dq[i] + 0.5 * dt * k2v[i]
        _derivative(plant_cf, plant_chain, work, friction, faults, k, t + 0.5 * dt, qs, dqs, held, tau, k3v)
        for i in range(n):
            k3q[i] = dqs[i]
            qs[i] = q[i] + dt * k3q[i]
            dqs[i] = dq[i] + dt * k3v[i]
        _derivative(plant_cf, plant_chain, work, friction, faults, k, t + dt, qs, dqs, held, tau, k4v)
        for i in range(n):
            k4q[i] = dqs[i]
            q[i] += dt / 6.0 * (dq[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i])
            dq[i] += dt / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i])
        for i in range(n):
            if not (abs(q[i]) <= div_limit and abs(dq[i]) <= 100.0 * div_limit):
                _stopped(js, q, dq, qd_now, u, held, tau, True, t + dt, rec_t, rec, n_rec)
                return n_rec, k + 1, DIVERGED, _culprit(q, dq, tau, div_limit)
    return n_rec, n_steps, OK, -1


@njit(cache=True)
def _armature(chain, out):
    """The chain's rotor inertias into ``out`` (zeros for the closed form, whose chain is None)."""
    if chain is None:
        return
    for i in range(out.shape[0]):
        out[i] = chain[7][i]


_N_VECTORS = 36      # the loop's work vectors of n entries (_vectors)


@njit(cache=True)
def _vectors(arena, n):
    """The first _N_VECTORS * n entries of ``arena`` as 36 vectors of n."""
    return (arena[0:n], arena[n:2 * n], arena[2 * n:3 * n], arena[3 * n:4 * n], arena[4 * n:5 * n],
            arena[5 * n:6 * n], arena[6 * n:7 * n], arena[7 * n:8 * n], arena[8 * n:9 * n], arena[9 * n:10 * n],
            arena[10 * n:11 * n], arena[11 * n:12 * n], arena[12 * n:13 * n], arena[13 * n:14 * n],
            arena[14 * n:15 * n], arena[15 * n:16 * n], arena[16 * n:17 * n], arena[17 * n:18 * n],
            arena[18 * n:19 * n], arena[19 * n:20 * n], arena[20 * n:21 * n], arena[21 * n:22 * n],
            arena[22 * n:23 * n], arena[23 * n:24 * n], arena[24 * n:25 * n], arena[25 * n:26 * n],
            arena[26 * n:27 * n], arena[27 * n:28 * n], arena[28 * n:29 * n], arena[29 * n:30 * n],
            arena[30 * n:31 * n], arena[31 * n:32 * n], arena[32 * n:33 * n], arena[33 * n:34 * n],
            arena[34 * n:35 * n], arena[35 * n:36 * n])


@njit(cache=True)
def _depth(hw):
    """Samples of command history the modules' sensor delays need (1: none)."""
    depth = 1
    for i in range(hw.shape[0]):
        depth = max(depth, int(hw[i, H.H_DELAY]) + 1)
    return depth


@njit(cache=True)
def _scratch_size(networks):
    fq, fdq, bf, cg, bg, cpo, bpo, cpc, bpc, g_on_f_axis = networks
    return fq.shape[0] * fdq.shape[0] + cg.shape[0] + cpo.shape[0] + cpc.shape[0]


@njit(cache=True)
def _arena_size(networks, hw, n):
    """Entries of the arena run_loop carves its work arrays from."""
    depth = _depth(hw)
    return _N_VECTORS * n + _scratch_size(networks) + 3 * n + 3 * n * depth + n * (depth + 1) + 3 * n * n


@njit(cache=True)
def _pick_up(chain, local, row):
    """The payload is attached: the last link takes the combined mass, com and inertia of ``row``,
    and the plant's local split (for the recorded coupling) the rows that follow them."""
    if chain is None:
        return
    j = chain[3].shape[0] - 1
    chain[3][j] = row[1]
    for a in range(3):
        chain[4][j, a] = row[2 + a]
        for b in range(3):
            chain[5][j, a, b] = row[5 + 3 * a + b]
    for i in range(local.shape[0]):
        for c in range(4):
            local[i, c] = row[14 + 4 * i + c]


@njit(cache=True, inline="always")
def _record_sensed(qm, dqm, tau_s, taum, held, rec, r):
    """The sensed signals of a sample as the modules used them, the true output torque (NaN where
    no module reads one) and what the actuators delivered before any fault."""
    for i in range(qm.shape[0]):
        rec[R_QM, r, i] = qm[i]
        rec[R_DQM, r, i] = dqm[i]
        rec[R_TAUS, r, i] = tau_s[i]
        rec[R_TAUM, r, i] = taum[i]
        rec[R_UA, r, i] = held[i]


@njit(cache=True)
def _culprit(q, dq, tau, div_limit):
    """The joint a diverged state is blamed on: of the joints out of bounds (one NaN spreads to
    every joint of a chain within a step), the one with the largest delivered torque of the last
    RK4 stage, a non-finite one counting as the largest; the first on ties."""
    best = -1
    worst = -1.0
    for i in range(q.shape[0]):
        if not (abs(q[i]) <= div_limit and abs(dq[i]) <= 100.0 * div_limit):
            size = abs(tau[i]) if abs(tau[i]) <= _FINITE_MAX else np.inf
            if size > worst:
                best = i
                worst = size
    return best


@njit(cache=True)
def _stopped(js, q, dq, qd, u, held, tau, after_step, t, rec_t, rec, r):
    """Where the run stopped, into record slot ``r`` (the one after the kept samples) if the
    record has it: t, q, q_d, dq, u and f_a_hat of every joint, and f_a (the delivered torque of
    the last RK4 stage minus what the healthy actuator delivers) after a plant step, else NaN.
    Only the divergence message reads it."""
    if r >= rec_t.shape[0]:
        return
    rec_t[r] = t
    for i in range(q.shape[0]):
        rec[R_Q, r, i] = q[i]
        rec[R_QD, r, i] = qd[i]
        rec[R_DQ, r, i] = dq[i]
        rec[R_U, r, i] = u[i]
        rec[R_FA, r, i] = tau[i] - held[i] if after_step else np.nan
        rec[R_FAHAT, r, i] = js[i, L.FA_HAT]


@njit(cache=True, inline="always")
def _record(local, jp, js, q, dq, qd, u, held, tau, net, ddq, rec, r):
    """Store one sample; ``held`` is what the healthy actuator delivers for the command u,
    ``tau`` = held + f_a, ``net`` = tau - F(q, dq) as ``accelerations`` left it for this state,
    and ``ddq`` the actual acceleration at this sample; each module's recorded states are the
    columns its parameter row names (layout.REC), the coupling Z_i that of tally.coupling."""
    n = q.shape[0]
    for i in range(n):
        x = js[i]
        rec[R_Q, r, i] = q[i]
        rec[R_QD, r, i] = qd[i]
        rec[R_DQ, r, i] = dq[i]
        rec[R_U, r, i] = u[i]
        rec[R_FA, r, i] = tau[i] - held[i]
        rec[R_FAHAT, r, i] = x[L.FA_HAT]
        rec[R_Z, r, i] = T.coupling(local, i, q, net, ddq)
        for k in range(7):
            rec[R_X1 + k, r, i] = x[int(jp[i, L.REC + k])]


@njit(cache=True, error_model="numpy", nogil=True)
def run_borrowed(arm, model, faults, traj, modules, grid, record, tally):
    """``run_loop`` on borrowed inputs (engine/borrow.py): what a run calls from Python, which
    holds every input array until it returns; its work arrays are carved from one arena, borrowed
    too and kept alive here until the loop returns, and the settling stacks (committed as they fill)."""
    arena = np.empty(_arena_size(modules.networks, modules.hardware, grid.q0.shape[0]))
    stack = np.empty((int(tally.spec[T.ROWS]), int(tally.spec[T.CAP]), 2))
    out = run_loop(borrowed(arm), borrowed(model), borrowed(faults), borrowed(traj), borrowed(modules),
                   borrowed(grid), borrowed(record), borrowed(tally), borrowed(arena), borrowed(stack))
    T.settle(borrowed(tally), stack, grid.dt, grid.ctrl_every)
    arena[0] = 0.0        # the arena lives until the loop has returned
    return out
