"""Where the compiled closed loop's time goes, and how far it is from the floor (``make bench``).

For three arms (configuration A: the closed-form 2-link arm; configuration B: a 4-joint serial
chain; the shipped 6-DOF modular arm, ``modular_6dof``), each run 3 s with its faults from 0.5 s
at dt = control period = 1e-4 s:

* each part of the loop is timed inside its own numba loop over the states of a recorded run of
  that scenario, compiled with run_loop's options and called on borrowed inputs as run_loop is,
  in ns per call: one plant RK4 stage (``accelerations``, friction included), the friction alone,
  the fault torques (after onset), the references, recording, the loop's own RK4 combinations,
  copies and checks, the sensors (hardware.sense with the realistic preset's rows, all three
  sensors read; not in these ideal loops), and per joint module its RBF bases, its local model
  f_i, each observer and its controller (the component steps called as the generated dispatch
  calls them) and ``joint_step`` whole. A module's parts are timed cumulatively (RBF; + f_i;
  + observer; + controller) and taken by difference; the module's rest is ``joint_step`` less them;
* the whole loop per plant step (``sim.simulate``, wall / steps) against the sum of the parts,
  each weighted by its calls per plant step (4 RK4 stages; the modules and the references once
  per control period; recording once per record period). ``repeat`` rounds, each timing every
  part and one run, the best of each kept;
* the floor: per part, the transcendental calls and the flops its math needs (each count derived
  in a comment below), at this machine's cost of each: every function timed in a numba loop of
  independent calls over the arguments the parts give it in that arm's run (gathered from the
  parts run in pure Python), a flop as a fused multiply-add of a dependency-free loop, a part
  needing at least max(multiplies, adds) of them. The transcendental counts are checked against
  the calls each timed part makes, run in pure Python with numpy and math counted
  (``check_counts``; tests/test_bench_parts.py).

``python benchmarks/bench_parts.py`` prints the tables, ``--json`` the dict of ``measure()``.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import pickle
import subprocess
import sys
import time
import types
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit

from dftc.components import registry
from dftc.components.expr import (OP_ADD, OP_ATAN, OP_ATAN2, OP_COS, OP_DIV, OP_EXP, OP_LOG, OP_MUL, OP_POW,
                                  OP_SIN, OP_SQRT, OP_SUB, OP_TAN, OP_TANH)
from dftc.components.local_model import f_nominal
from dftc.components.rbf import rbf_eval, rbf_eval_grid2
from dftc.components.signals import JointSignals
from dftc.components.faults import add_fault_torques, onset_step
from dftc.engine import arm_model, sim
from dftc.engine import hardware as H
from dftc.engine import layout as L
from dftc.engine import loop as engine_loop
from dftc.engine.borrow import borrowed
from dftc.engine.generate import loops
from dftc.engine.inputs import JointInputs
from dftc.engine.joint import bases_of, joint_step
from dftc.engine.loop import _FINITE_MAX, _record, _record_sensed
from dftc.engine.trajectory import reference
from dftc.io import scenario
from dftc.io.machine import cpu_name
from dftc.robot.friction import COULOMB, COULOMB_VEL, POS_AMP, STRIBECK, VISCOUS
from dftc.robot.plant import CLOSED_FORM_2LINK, accelerations, local_array, plant_friction

HERE = Path(__file__).resolve().parent
ARMS = ("paper_config_a", "paper_config_b", "modular_6dof")
DURATION = 3.0         # s per run
ONSET = 0.5            # s: every fault's onset, so that most of the run is after it
TARGET_S = 0.02        # s of wall time per timed call of a part's loop
TRANSCENDENTAL = ("sin", "cos", "tan", "exp", "log", "sqrt", "tanh", "atan", "atan2", "pow")
PRICED = ("sincos", *TRANSCENDENTAL)   # sincos: the sine and cosine of one argument, one call


# ---------------------------------------------------------------------------------------------
# The floor: what each part's math needs, per call. Counts are Counters of the transcendental
# names above, "sincos" (the sine and the cosine of one argument, which the compiler makes one
# call) and "mul", "add", "div". Every product and reciprocal of constants (gains times Ts,
# 1 / v_c, 1 / M_i, the arm's inertial combinations) is taken as computed once per run.
# ---------------------------------------------------------------------------------------------

def _n(**kw) -> Counter:
    return Counter({k: v for k, v in kw.items() if v})


def _times(c: Counter, k: float) -> Counter:
    return Counter({name: v * k for name, v in c.items()})


def friction_count(row) -> Counter:
    """One plant joint's friction (robot/friction.py plant_friction) and net = tau - F."""
    # F = fv dq [1m]; + a sin(w q) [w q 1m, sin, a . 1m, + 1a] where a != 0; + fc sgn(dq), sgn
    # regularised as tanh(dq / v_c) [dq (1/v_c) 1m, tanh, fc . 1m, + 1a] where fc != 0 (v_c = 0: the
    # sign, no flop); + s exp(-(dq/v_s)^2) sgn(dq) [1m, square 1m, exp, s . 1m, . sgn 1m, + 1a; the term
    # is written with its own sgn: a second tanh] where s != 0; net = tau - F [1a].
    c = _n(mul=1, add=1)
    if row[POS_AMP] != 0.0:
        c += _n(mul=2, add=1, sin=1)
    if row[COULOMB] != 0.0:
        c += _n(mul=2, add=1, tanh=int(row[COULOMB_VEL] > 0.0))
    if row[STRIBECK] != 0.0:
        c += _n(mul=4, add=1, exp=1, tanh=int(row[COULOMB_VEL] > 0.0))
    return c


def closed_form_count() -> Counter:
    """M(q)^-1 (net - C dq - G) of the 2-link arm (robot/closed_form.py), per stage."""
    # c2, s2 = cos q2, sin q2 [sincos], s1 = sin q1, s12 = sin(q1 + q2) [1a, 2 sin];
    # M11 = a + 2b c2 [1m 1a], M12 = d + b c2 [1m 1a], h = -b s2 [1m];
    # G1 = -k1 s1 - k2 s12 [2m 1a], G2 = -k2 s12 [1m];
    # r1 = tau1 - h dq2 (dq1 + (dq1 + dq2)) - G1 [2m 4a], r2 = tau2 + h dq1^2 - G2 [2m 2a];
    # det = M11 M22 - M12^2 [2m 1a], 1 / det [1 div];
    # ddq1 = (M22 r1 - M12 r2) / det, ddq2 = (M11 r2 - M12 r1) / det [3m 1a each].
    return _n(sin=2, sincos=1, mul=18, add=13, div=1)


def aba_count(n: int) -> Counter:
    """Forward dynamics of an n-joint chain by the articulated-body algorithm in base coordinates
    (robot/aba.py), per stage."""
    # Outward, joint i: A = R R0_i [27m 18a]; p += R p0_i [9m 9a]; E = Rot(axis, q_i) by Rodrigues
    # [sincos q_i; t = 1 - c 1a; 3 diagonal t a_k^2 + c 3m 3a; 3 t a_j a_k and 3 s a_k shared by the
    # 6 off-diagonal entries 6m 6a]; R = A E [27m 18a]; z = A axis [9m 6a]; p x z [6m 3a];
    # body inertia about the base origin: c = R com + p [9m 9a], R J [27m 18a], h = m c [3m],
    # the 6 entries of Ibar [27m 21a]; S dq_i [6m]; c_i = v x S dq_i [18m 12a]; v += S dq_i [6a];
    # bias force v x* I v [42m 30a]: 219m 160a. Joint 0 (parent at rest in the base frame) has
    # A, p constant and c_0 = 0: 165m 121a.
    # Inward, joint i: add the body [21a]; U = I^A S [36m 30a]; D = S.U + armature [6m 6a], 1 / D
    # [1 div]; u = tau - S.p^A [6m 6a]; for i > 0 the parent's share: I^A - U U^T / D [27m 21a],
    # u / D [1m], I^a c [36m 30a], p^a [6m 12a]: 118m 126a (joint 0: 48m 63a).
    # Acceleration pass, joint i: a += c_i [6a]; (u - U.a) / D [7m 6a]; a += S ddq_i [6m 6a]: 13m
    # 18a; joint 0 has c_0 = 0 [-6a], the last joint's a is not needed [-6m 6a].
    outward = _times(_n(mul=219, add=160), n - 1) + _n(mul=165, add=121)
    inward = _times(_n(mul=118, add=126), n - 1) + _n(mul=48, add=63, div=n)
    accel = Counter({"mul": 13 * n - 6, "add": 18 * n - 12})
    return outward + inward + accel + _n(sincos=n)


def stage_count(b) -> Counter:
    """One RK4 stage: ``accelerations`` (friction, then the rigid-body forward dynamics)."""
    rigid = closed_form_count() if b.plant.kind == CLOSED_FORM_2LINK else aba_count(b.plant.n)
    return rigid + friction_total(b)


def friction_total(b) -> Counter:
    return sum((friction_count(row) for row in b.plant.friction), Counter())


_EXPR_OPS = {OP_ADD: "add", OP_SUB: "add", OP_MUL: "mul", OP_DIV: "div", OP_POW: "pow", OP_SIN: "sin",
             OP_COS: "cos", OP_TAN: "tan", OP_EXP: "exp", OP_LOG: "log", OP_SQRT: "sqrt", OP_TANH: "tanh",
             OP_ATAN: "atan", OP_ATAN2: "atan2"}
# the library's fault kinds (components/fault_library.py), beyond s = t - onset [1a] and, for an
# added fault, tau + f [1a]: incipient value min(s / ramp, 1) [2m]; intermittent's s mod period
# [1 div 1m 1a]; oscillatory amplitude sin(w s + phase) [2m 1a, sin]; loss of effectiveness (1 - k) u
# [1m]; bias, stuck, free swinging, saturation: no flop beyond the sum.
_FAULT_KINDS = {"bias": _n(), "incipient": _n(mul=2), "intermittent": _n(mul=1, add=1, div=1),
                "oscillatory": _n(mul=2, add=1, sin=1), "loss_of_effectiveness": _n(mul=1), "stuck": _n(),
                "free_swinging": _n(), "saturation": _n()}


def faults_count(b) -> Counter | None:
    """The fault torques of one stage after every onset (components/faults.py add_fault_torques);
    an expression counts the operations of its program, a constant one (no variable) none; None
    for a kind the library does not have."""
    f = b.faults
    names = {registry.code("fault", c.name): c.name for c in registry.components("fault")}
    const = f.constants()[0]
    total = Counter()
    for k in range(f.joint.shape[0]):
        kind = names[int(f.kind[k])]
        added = _n(add=2) if not f.acts[k] else _n(add=1)
        if kind == "expression":
            ops = f.code[f.code_offsets[k]:f.code_offsets[k + 1]:2]
            total += added + (Counter() if const[k] else Counter(_EXPR_OPS[o] for o in ops if o in _EXPR_OPS))
        elif kind in _FAULT_KINDS:
            total += added + _FAULT_KINDS[kind]
        else:
            return None
    return total


def references_count(b) -> Counter:
    """q_d, dq_d, ddq_d of every joint (engine/trajectory.py): per term the sine and cosine of
    w t + phi [sincos] and four multiply-adds (w t + phi; q += a s; dq += (a w) c; ddq -= (a w^2) s)."""
    terms = int(b.trajectory[1].sum())
    return _n(sincos=terms, mul=4 * terms, add=4 * terms)


def rbf_count(b) -> Counter:
    """A module's f and g bases (components/rbf.py): the separable n0 x n1 grid needs n0 + n1
    exponentials, each of -(x - c)^2 / (2 b^2) [1a 2m], and n0 n1 products; g, unless it is the
    grid's q axis, kg more."""
    nw = b.networks
    n0, n1 = nw.f.axes[0].shape[0], nw.f.axes[1].shape[0]
    c = _n(exp=n0 + n1, mul=2 * (n0 + n1) + n0 * n1, add=n0 + n1)
    if not nw.g.is_axis_of(nw.f, 0):
        c += _n(exp=nw.g.size, mul=2 * nw.g.size, add=nw.g.size)
    return c


def local_model_count(b, i: int) -> Counter:
    """f_i = -(G_i(q_i) + F_i(q_i, dq_i)) / M_i, Eq (5) (components/local_model.py): G_i = a sin q +
    b cos q + c [sincos, 2m 2a]; F_i by Eq (63) as the plant's friction without Stribeck term;
    -(G + F) g_i [1m 1a]. Nothing where the module does not use its nominal model."""
    m = b.params[i, L.MODEL_START:L.MODEL_END]
    if m[L.USE_NOMINAL - L.MODEL_START] == 0.0:
        return Counter()
    row = np.zeros(7)
    row[[VISCOUS, COULOMB, POS_AMP, COULOMB_VEL]] = [m[L.FV - L.MODEL_START], m[L.FC - L.MODEL_START],
                                                     m[L.FP_AMP - L.MODEL_START], m[L.FVC - L.MODEL_START]]
    return _n(sincos=1, mul=3, add=3) + friction_count(row) - _n(add=1)   # no tau - F


def _sizes(b):
    s = b.networks.sizes
    return s["f"], s["g"], s["p_observer"], s["p_controller"]


def observer_count(b, c) -> Counter | None:
    """The DSMO's estimate and update (components/dsmo.py), Eqs (8)-(26), per sample."""
    if c.name != "local":
        return None
    kf, kg, kpo, _ = _sizes(b)
    # estimate: e2 [1a]; v2s = k2 e2 / (|e2| + sigma) [1m 1a 1div]; g-hat = g + theta_g.sigma_g
    # [kg m, kg a]; f-hat_a = (v2s + delta) / g-hat [1a 1div].
    # update: e1 [1a]; f-hat = f_i + theta_f.sigma_f [kf m kf a]; sigma_p(|e2|) [kpo exp, 2kpo m, kpo a];
    # v = sgn(e2) theta_p.sigma_p [kpo+1 m, kpo a]; x1 += Ts (x2 + k1 sgn e1) [2m 2a]; x2 += Ts (f-hat
    # + g-hat u + v + v2s + delta) [2m 5a]; theta_f += (Ts eta_f e2) sigma_f [1m, kf m kf a]; theta_g
    # += (Ts eta_g e2 u_last) sigma_g [2m, kg m kg a]; theta_p += (Ts eta_p |e2|) sigma_p [1m, kpo m
    # kpo a]; delta += Ts lambda e2 [1m 1a].
    return _n(exp=kpo, mul=2 * kf + 2 * kg + 4 * kpo + 11, add=2 * kf + 2 * kg + 3 * kpo + 12, div=2)


def controller_count(b, c, i: int) -> Counter | None:
    """The dual closed loop (components/dual_loop.py), Eqs (34)-(55), per sample."""
    if c.name != "dftc":
        return None
    kf, kg, _, kpc = _sizes(b)
    phi = b.params[i, L.PHI] > 0.0
    # e_p [1a]; s_p = e_p + k1 int e_p [1m 1a]; w_d = dq_d + k1 e_p + rho1 s_p [2m 2a]; e_v [1a];
    # s_v = e_v + k2 int e_v [1m 1a]; de_p [1a]; dw_d = ddq_d + k1 de_p + rho1 (de_p + k1 e_p) [2m 3a];
    # f-hat, g-hat [kf + kg m, kf + kg a]; sigma_p(|s_v|) [kpc exp, 2kpc m, kpc a]; v = -sgn theta_p.
    # sigma_p [kpc+1 m, kpc a]; u_c = (-f-hat - v + dw_d + k2 e_v + mu s_v + rho2 sw) / g-hat [3m 5a
    # 1div; sw = sat(s_v / phi) 1m more where phi > 0]; u = u_c - f-hat_a [1m 1a]; theta_f [1m, kf m
    # kf a]; theta_g [2m, kg m kg a]; |s_v| - dead zone [1a], theta_p [1m, kpc m kpc a]; the two
    # integrals [2m 2a].
    return _n(exp=kpc, mul=2 * kf + 2 * kg + 4 * kpc + 17 + int(phi), add=2 * kf + 2 * kg + 3 * kpc + 19, div=1)


def recording_count(b) -> Counter:
    """One recorded sample (engine/loop.py _record): per joint G_i(q_i) [sincos, 2m 2a], the
    coupling Z_i = net_i - M_i ddq_i - G_i [1m 2a] and f_a = tau - u_actuator [1a]; 19 n + 1 stores."""
    return _times(_n(sincos=1, mul=3, add=5), b.plant.n)


def normal_count() -> Counter:
    """One normal of engine/noise.py: Box-Muller, cos branch, on two Philox words (its integer
    rounds are no flops): two units (w + 1/2) 2^-52 [2m 2a]; sqrt(-2 log u0) [log, sqrt, 1m];
    cos(2 pi u1) [cos, 1m]; the product [1m]."""
    return _n(log=1, sqrt=1, cos=1, mul=5, add=2)


def sensors_count(hw, torque: bool) -> Counter:
    """One sample of every module's sensors (engine/hardware.py sense) for the rows ``hw``."""
    total = Counter()
    for h in hw:
        # position res floor(q / res + 1/2) [2m 2a]; velocity: the filtered difference (x - x_prev) / Ts
        # and y = raw + a (y_prev - raw) [2m 3a], or dq + noise [1m 1a + a normal]; torque (1 + e) tau
        # + bias [1m 1a], its filter [1m 2a], + noise [1m 1a + a normal], at its resolution [2m 2a].
        c = _n(mul=2, add=2) if h[H.H_Q_RES] != 0.0 else Counter()
        if h[H.H_VEL_DIFF] != 0.0:
            c += _n(mul=2, add=3)
        elif h[H.H_VEL_NOISE] != 0.0:
            c += _n(mul=1, add=1) + normal_count()
        if torque:
            c += _n(mul=2, add=3)
            if h[H.H_TAU_NOISE] != 0.0:
                c += _n(mul=1, add=1) + normal_count()
            if h[H.H_TAU_RES] != 0.0:
                c += _n(mul=2, add=2)
        total += c
    return total


def integrator_count(n: int) -> Counter:
    """What one plant step of RK4 adds around its four stages (engine/loop.py run_loop): the inputs
    of stages 2-4, q + c dq and dq + c ddq [3 x 2 x (1m 1a)], and q += dt/6 (dq + 2 k2 + 2 k3 + k4)
    and the same for dq [2 x (3m 4a)], per joint; the checks and copies are no flops."""
    return _times(_n(mul=12, add=14), n)


def floor_ns(c: Counter | None, ops: dict) -> float | None:
    """What counts ``c`` cost at least on this machine: every transcendental call and division at
    its measured cost (``ops``, ns per call), the multiplies and adds as max(mul, add) fused
    multiply-adds."""
    if c is None:
        return None
    return (sum(c[k] * ops[k] for k in PRICED if c[k]) + c["div"] * ops["div"]
            + max(c["mul"], c["add"]) * ops["fma"])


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
    fq, fdq, bf, cg, bg, cpo, bpo, cpc, bpc, g_on_f_axis = networks
    b = bases_of(networks, scratch)
    m = p[L.MODEL_START:L.MODEL_END]
    acc = 0.0
    for _ in range(passes):
        for k in range(q.shape[0]):
            rbf_eval_grid2(fq, fdq, bf, q[k], dq[k], b.sig_f, b.sig_g, g_on_f_axis)
            if not g_on_f_axis:
                rbf_eval(cg, bg, q[k], 0.0, b.sig_g)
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
    fq, fdq, bf, cg, bg, cpo, bpo, cpc, bpc, g_on_f_axis = networks
    p0, p1, s0, s1, w0, w1 = blocks
    b = bases_of(networks, scratch)
    m = p[L.MODEL_START:L.MODEL_END]
    acc = 0.0
    for _ in range(passes):
        u_then = 0.0
        for k in range(q.shape[0]):
            rbf_eval_grid2(fq, fdq, bf, q[k], dq[k], b.sig_f, b.sig_g, g_on_f_axis)
            if not g_on_f_axis:
                rbf_eval(cg, bg, q[k], 0.0, b.sig_g)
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
    fq, fdq, bf, cg, bg, cpo, bpo, cpc, bpc, g_on_f_axis = networks
    p0, p1, s0, s1, w0, w1 = blocks
    b = bases_of(networks, scratch)
    m = p[L.MODEL_START:L.MODEL_END]
    acc = 0.0
    for _ in range(passes):
        u_then = 0.0
        for k in range(q.shape[0]):
            rbf_eval_grid2(fq, fdq, bf, q[k], dq[k], b.sig_f, b.sig_g, g_on_f_axis)
            if not g_on_f_axis:
                rbf_eval(cg, bg, q[k], 0.0, b.sig_g)
            f_nom = f_nominal(m, q[k], dq[k])
            s = JointSignals(q[k], dq[k], qd[k], dqd[k], ddqd[k], np.nan, 0.0, u_then, x[L.FA_HAT], fa_hat[k], f_nom)
            acc += _controller_step(p[p0:p1], x[s0:s1], x[w0:w1], s, m, b, Ts)
            u_then = u[k]
    return acc


@njit
def _joint_step_loop(p, x, networks, scratch, q, dq, qd, dqd, ddqd, Ts, passes):
    b = bases_of(networks, scratch)
    acc = 0.0
    for _ in range(passes):
        u = 0.0
        for k in range(q.shape[0]):
            u = joint_step(p, x, JointInputs(q[k], dq[k], qd[k], dqd[k], ddqd[k], np.nan, 0.0, 0.0, u, np.nan),
                           networks, b, Ts)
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


def _copy(dispatcher, replace: dict, tag: str, options: dict):
    """A numba function of this file compiled anew with ``options``, its globals named in
    ``replace`` swapped, cached under its name and ``tag``."""
    py = getattr(dispatcher, "py_func", dispatcher)       # NUMBA_DISABLE_JIT: the function itself
    g = dict(py.__globals__)
    g.update(replace)
    f = types.FunctionType(py.__code__, g, py.__name__, py.__defaults__, py.__closure__)
    f.__qualname__ = f"{py.__qualname__}_{tag}"
    f.__module__ = py.__module__
    return njit(cache=True, **options)(f)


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
    inner = _copy(kernel, {k: v for k, v in names.items() if k in py.__globals__}, tag, _options(run_loop))
    entry = _copy(_entry, {"_timed": inner}, f"{py.__name__}_{tag}", _options(outer))
    return inner, entry


_COMPILED: dict = {}


def compiled(kernel, tag: str = "", replace: dict | None = None) -> tuple:
    """``_compile`` once per kernel, tag and registered set."""
    key = (getattr(kernel, "py_func", kernel).__name__, tag, registry.key())
    if key not in _COMPILED:
        _COMPILED[key] = _compile(kernel, tag or "x", replace)
    return _COMPILED[key]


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
                b.faults.compiled(dt), steps[first:first + k], rows("t", k, first), rows("q", k, first),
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
                p, x0[i].copy(), nets, np.zeros(width), *s(k, ("q", "dq", "qd", "dqd", "ddqd")), Ts, P), N, whole))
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


# ---------------------------------------------------------------------------------------------
# The transcendental calls a part makes, counted in pure Python: in a process of its own with
# NUMBA_DISABLE_JIT=1 (the engine's uncompiled form), numpy and math replaced in the modules of
# dftc and of this file by stand-ins that count.
# ---------------------------------------------------------------------------------------------

_ALIASES = {"arctan": "atan", "arctan2": "atan2", "power": "pow"}
VERIFIED = tuple(t for t in TRANSCENDENTAL if t != "pow")     # x ** y is an operator, not a call


class _Counted:
    """numpy or math, with every call of a transcendental function counted in ``tally`` and its
    first argument kept in ``seen`` under the function's name."""

    def __init__(self, module, tally: Counter, seen: dict):
        self._module, self._tally, self._seen = module, tally, seen

    def __getattr__(self, name):
        f = getattr(self._module, name)
        key = _ALIASES.get(name, name)
        if key not in TRANSCENDENTAL:
            return f
        tally, seen = self._tally, self._seen

        def counted(*args):
            tally[key] += 1
            seen.setdefault(key, []).append(float(args[0]))
            return f(*args)
        return counted


def _count_calls(tally: Counter, seen: dict) -> None:
    """From now on, numpy and math count in every loaded module of dftc and in this one."""
    for name, mod in list(sys.modules.items()):
        if name.startswith("dftc") or name == __name__:
            for k, v in list(vars(mod).items()):
                if v is np or v is math:
                    setattr(mod, k, _Counted(v, tally, seen))


def _calls_of(c: Counter) -> Counter:
    """The calls counts ``c`` make: a sincos is a sin and a cos call (the compiler merges them)."""
    return Counter({t: c[t] for t in VERIFIED if c[t]}) + _n(sin=c["sincos"], cos=c["sincos"])


def _pools(seen: dict) -> dict:
    """Arguments per function; "sincos" those of both a sin and a cos call, taken from each."""
    sin, cos = Counter(seen.pop("sin", [])), Counter(seen.pop("cos", []))
    both = sin & cos
    out = {k: np.array(v) for k, v in seen.items()}
    for name, pool in (("sin", sin - both), ("cos", cos - both), ("sincos", both)):
        if pool:
            out[name] = np.array(list(pool.elements()))
    return out


def _pure_child() -> None:
    """The counting process: reads [(arm, duration, signals, samples)] (pickle, stdin); writes per
    arm each part's analytic counts and the calls its first ``samples`` samples make, and the
    arguments each function gets over all the samples (pickle, stdout)."""
    jobs = pickle.load(sys.stdin.buffer)
    tally, seen = Counter(), {}
    cases = [(Case.of(arm_scenario(name, duration), sig), samples) for name, duration, sig, samples in jobs]
    _count_calls(tally, seen)
    out = []
    with np.errstate(all="ignore"):     # the noise's Philox words wrap, as they do compiled
        for case, samples in cases:
            parts = []
            for p in case.parts:
                tally.clear()
                k = min(samples, p.samples)
                p.loop[0](*p.args(k, 1))
                parts.append({"name": p.name, "joint": p.joint, "samples": k, "calls": dict(tally),
                              "counts": None if p.counts is None else dict(p.counts)})
            seen.clear()
            for p in case.parts:
                if not p.name.endswith("+"):       # the cumulative module loops: their arguments again
                    p.loop[0](*p.args(p.samples, 1))
            out.append({"arm": case.name, "parts": parts, "pools": _pools(seen)})
    sys.stdout.buffer.write(pickle.dumps(out))


def pure_calls(jobs: list) -> list:
    """``_pure_child``'s answer for ``jobs`` [(arm, duration, signals, samples)]."""
    code = f"import sys; sys.path.insert(0, {str(HERE)!r}); import bench_parts; bench_parts._pure_child()"
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    done = subprocess.run([sys.executable, "-c", code], input=pickle.dumps(jobs), env=env, capture_output=True,
                          check=False, timeout=1800)
    if done.returncode:
        raise RuntimeError(f"bench_parts: the counting process failed: {done.stderr.decode()[-2000:]}")
    return pickle.loads(done.stdout)


def mismatches(answer: list) -> list[str]:
    """Every part whose counted calls differ from its analytic transcendental counts, one line each."""
    bad = []
    for arm in answer:
        for p in arm["parts"]:
            if p["counts"] is None:
                continue
            want = _times(_calls_of(Counter(p["counts"])), p["samples"])
            if Counter(p["calls"]) != want:
                where = "" if p["joint"] is None else f" (joint {p['joint'] + 1})"
                bad.append(f"{arm['arm']} {p['name']}{where}: calls {p['calls']}, analytic {dict(want)}")
    return bad


def subsample(sig: dict, samples: int) -> dict:
    """About ``samples`` samples spread over the run."""
    step = max(1, sig["q"].shape[0] // samples)
    return {k: v[::step] for k, v in sig.items()}


# ---------------------------------------------------------------------------------------------
# This machine: what a transcendental call, a division and a fused multiply-add cost.
# ---------------------------------------------------------------------------------------------

def _op_loop(fn):
    @njit
    def loop(x, passes):
        a0 = a1 = a2 = a3 = 0.0
        for _ in range(passes):
            for i in range(0, x.shape[0], 4):
                a0 += fn(x[i])
                a1 += fn(x[i + 1])
                a2 += fn(x[i + 2])
                a3 += fn(x[i + 3])
        return a0 + a1 + a2 + a3
    return loop


@njit(fastmath={"contract"})
def _fma_loop(m, c, passes):
    """16 independent chains of a * m + c: as many fused multiply-adds in flight as the core can
    issue (scalar: no two chains share an instruction)."""
    a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = 1.0
    b0 = b1 = b2 = b3 = b4 = b5 = b6 = b7 = 2.0
    for _ in range(passes):
        a0 = a0 * m + c
        a1 = a1 * m + c
        a2 = a2 * m + c
        a3 = a3 * m + c
        a4 = a4 * m + c
        a5 = a5 * m + c
        a6 = a6 * m + c
        a7 = a7 * m + c
        b0 = b0 * m + c
        b1 = b1 * m + c
        b2 = b2 * m + c
        b3 = b3 * m + c
        b4 = b4 * m + c
        b5 = b5 * m + c
        b6 = b6 * m + c
        b7 = b7 * m + c
    return a0 + a1 + a2 + a3 + a4 + a5 + a6 + a7 + b0 + b1 + b2 + b3 + b4 + b5 + b6 + b7


def _inline(f):
    return njit(inline="always")(f)


# each operation, and the arguments it is timed over where the loop gives it none (engine-typical
# ranges: angles and phases of a few rad, RBF exponents down to -12, tanh around its curved part)
OPS = {"sincos": (_inline(lambda v: np.sin(v) + np.cos(v)), -4.0, 4.0), "sin": (np.sin, -4.0, 4.0),
       "cos": (np.cos, -4.0, 4.0), "tan": (np.tan, -1.2, 1.2), "exp": (np.exp, -12.0, 0.0),
       "log": (np.log, 1e-3, 1.0), "sqrt": (np.sqrt, 0.0, 14.0), "tanh": (np.tanh, -5.0, 5.0),
       "atan": (np.arctan, -5.0, 5.0), "atan2": (_inline(lambda v: math.atan2(v, 0.7)), -5.0, 5.0),
       "pow": (_inline(lambda v: v ** 1.7), 0.1, 3.0), "div": (_inline(lambda v: 1.0 / v), 0.5, 3.0)}
_OP_LOOPS: dict = {}


def _best(call, repeat: int) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        call()
        best = min(best, time.perf_counter() - t0)
    return best


def op_costs(repeat: int = 5, pools: dict | None = None) -> tuple[dict, dict]:
    """(fixed, per_arm): ns per call of each operation of OPS (throughput: independent calls) over
    OPS's ranges, and for each arm of ``pools`` ({arm: argument_pools}) over the arguments it
    gives the function where it has them; "fma" per fused multiply-add. ``repeat`` rounds over
    all of them, the best of each kept."""
    rng = np.random.default_rng(7)
    jobs = {(None, name): rng.uniform(lo, hi, 4096) for name, (_, lo, hi) in OPS.items()}
    for arm, pool in (pools or {}).items():
        jobs.update({(arm, name): x for name, x in pool.items() if name in OPS and len(x)})
    timed = []
    for (arm, name), x in jobs.items():
        if name not in _OP_LOOPS:
            _OP_LOOPS[name] = _op_loop(OPS[name][0])
        x = np.resize(np.asarray(x, dtype=np.float64), 4 * max(1024, -(-len(x) // 4)))
        _OP_LOOPS[name](x, 1)
        passes = max(1, round(TARGET_S / _best(lambda: _OP_LOOPS[name](x, 1), 1)))
        timed.append(((arm, name), (lambda f=_OP_LOOPS[name], x=x, P=passes: f(x, P)), passes * x.size))
    _fma_loop(0.999999, 1e-7, 10)
    fma = 10_000_000
    timed.append(((None, "fma"), lambda: _fma_loop(0.999999, 1e-7, fma), 16 * fma))
    best = {key: math.inf for key, _, _ in timed}
    for _ in range(repeat):
        for key, call, _ in timed:
            best[key] = min(best[key], _best(call, 1))
    ns = {key: best[key] / calls * 1e9 for key, _, calls in timed}
    fixed = {name: v for (arm, name), v in ns.items() if arm is None}
    return fixed, {arm: {**fixed, **{name: v for (a, name), v in ns.items() if a == arm}} for arm in (pools or {})}


# ---------------------------------------------------------------------------------------------
# Timing, summing up, the floor.
# ---------------------------------------------------------------------------------------------

def time_parts(case: Case, sc, repeat: int = 5) -> tuple[dict, float]:
    """(ns per call of every part over all its samples, the loop's ns per plant step): ``repeat``
    rounds, each timing every part once (a call of about TARGET_S) and one run of ``sc``, the best
    of each kept; interleaved, so that the machine's drift reaches all alike."""
    passes = []
    for part in case.parts:
        part.run(part.samples, 1)                     # compiles, or loads from the disk cache
        passes.append(max(1, round(TARGET_S / max(_best(lambda: part.run(part.samples, 1), 1), 1e-6))))
    best = [math.inf] * len(case.parts)
    loop = math.inf
    for _ in range(repeat):
        tr = sim.simulate(sc)
        loop = min(loop, tr.wall_time_s / tr.steps)
        for j, part in enumerate(case.parts):
            args = part.args(part.samples, passes[j])     # fresh module states each time
            t0 = time.perf_counter()
            part.loop[1](args)
            best[j] = min(best[j], time.perf_counter() - t0)
    ns = {(p.name, p.joint): best[j] / (passes[j] * p.samples) * 1e9 for j, p in enumerate(case.parts)}
    return ns, loop * 1e9


SUMMED = ("plant_stage", "faults", "references", "joint_step", "recording", "integrator")   # the loop's parts


def summarise(case: Case, ns: dict, loop_ns: float, ops: dict) -> dict:
    """The parts of one arm: ``ns`` maps (part name, joint) to ns per call (time_parts)."""
    n, ce = case.b.plant.n, case.b.ctrl_every
    per_joint, counts_joint = {}, {}
    for i in range(n):
        k2 = ns["local_model+", i]
        obs = {f"observer_{o}": ns[f"observer_{o}+", i] - k2 for o in case.observers}
        ctrl = {f"controller_{case.controller}": ns[f"controller_{case.controller}+", i] - k2}
        row = {"rbf": ns["rbf", i], "local_model": k2 - ns["rbf", i], **obs, **ctrl,
               "module_rest": ns["joint_step", i] - k2 - sum(obs.values()) - sum(ctrl.values()),
               "joint_step": ns["joint_step", i]}
        for name, v in row.items():
            per_joint.setdefault(name, []).append(v)
        c = {p.name: p.counts for p in case.parts if p.joint == i}
        cum = {f"observer_{o}": c[f"observer_{o}+"] for o in case.observers}
        cum[f"controller_{case.controller}"] = c[f"controller_{case.controller}+"]
        row_c = {"rbf": c["rbf"], "local_model": c["local_model+"] - c["rbf"],
                 **{k: None if v is None else v - c["local_model+"] for k, v in cum.items()},
                 "module_rest": None if c["joint_step"] is None else Counter(), "joint_step": c["joint_step"]}
        for name, v in row_c.items():
            counts_joint.setdefault(name, []).append(v)
    arm = {p.name: ns[p.name, None] for p in case.parts if p.joint is None}
    arm["rigid_body"] = arm["plant_stage"] - arm["friction"]
    counts = {p.name: p.counts for p in case.parts if p.joint is None}
    counts["rigid_body"] = counts["plant_stage"] - counts["friction"]
    calls = {"plant_stage": 4.0, "friction": 4.0, "rigid_body": 4.0, "faults": 4.0 * case.fault_fraction,
             "references": 1.0 / ce, "recording": 1.0 / (ce * case.record_every), "integrator": 1.0,
             "sensors_realistic": 1.0 / ce}
    per_call = {**arm, **{k: float(np.mean(v)) for k, v in per_joint.items()}}
    per_step = {k: v * calls[k] for k, v in arm.items()}
    per_step.update({k: sum(v) / ce for k, v in per_joint.items()})
    calls.update({k: n / ce for k in per_joint})
    floor_call, floor_step, counts_step = {}, {}, {}
    for k, c in counts.items():
        floor_call[k] = floor_ns(c, ops)
        floor_step[k] = None if c is None else floor_call[k] * calls[k]
        counts_step[k] = None if c is None else dict(_times(c, calls[k]))
    for k, cs in counts_joint.items():
        fs = [floor_ns(c, ops) for c in cs]
        floor_call[k] = None if None in fs else float(np.mean(fs))
        floor_step[k] = None if None in fs else sum(fs) / ce
        counts_step[k] = None if None in cs else dict(_times(sum(cs, Counter()), 1.0 / ce))
    total = sum(per_step[k] for k in SUMMED if k in per_step)
    floor = None if any(floor_step.get(k, 0.0) is None for k in SUMMED) else sum(
        floor_step[k] for k in SUMMED if k in floor_step)
    order = ["plant_stage", "friction", "rigid_body", "faults", "references", "rbf", "local_model",
             *[f"observer_{o}" for o in case.observers], f"controller_{case.controller}", "module_rest",
             "joint_step", "recording", "integrator", "sensors_realistic"]
    order = [k for k in order if k in per_call]
    return {"ns_per_call": {k: per_call[k] for k in order}, "per_joint": per_joint,
            "calls_per_step": {k: calls[k] for k in order}, "ns_per_step": {k: per_step[k] for k in order},
            "share_of_step": {k: per_step[k] / loop_ns for k in order},
            "floor_ns_per_call": {k: floor_call[k] for k in order},
            "floor_ns_per_step_parts": {k: floor_step[k] for k in order},
            "floor_counts_per_step": {k: counts_step[k] for k in order},
            "loop_ns_per_step": loop_ns, "sum_of_parts_ns_per_step": total,
            "in_context_ns_per_step": loop_ns - total, "floor_ns_per_step": floor,
            "loop_over_floor": None if floor is None else loop_ns / floor}


KEYS = {"ns_per_call": "parts", "per_joint": "parts_per_joint", "calls_per_step": "parts_calls_per_step",
        "ns_per_step": "parts_ns_per_step", "share_of_step": "parts_share_of_step"}   # else the same name


def measure(repeat: int = 5, arms=ARMS, duration: float = DURATION, pool_samples: int = 300) -> dict:
    """Every arm's parts, the loop, the floor and this machine's costs, for results.json."""
    import numba
    cases = []
    for name in arms:
        sc = arm_scenario(name, duration)
        tr = sim.simulate(sc.replace("simulation.record_every", 1))      # the inputs; compiles the loop
        if not tr.completed:
            raise RuntimeError(f"{name}: {tr.message}")
        cases.append((sc, Case.of(sc, signals_of(tr))))
    answer = pure_calls([(sc.name, duration, subsample(c.sig, pool_samples), 2) for sc, c in cases])
    generic, ops = op_costs(repeat, {a["arm"]: a["pools"] for a in answer})
    per_arm, info = {}, {}
    for sc, case in cases:
        ns, loop_ns = time_parts(case, sc, repeat)
        per_arm[sc.name] = summarise(case, ns, loop_ns, ops[sc.name])
        info[sc.name] = {"joints": case.b.plant.n, "dt": sc.simulation["dt"],
                         "plant": "closed form" if case.b.plant.kind == CLOSED_FORM_2LINK else "serial chain (ABA)",
                         "control_period": sc.simulation["control_period"], "record_every": case.record_every,
                         "fault_fraction": case.fault_fraction, "duration_s": duration, "onset_s": ONSET}
    bad = mismatches(answer)
    out = {KEYS.get(k, k): {a: r[k] for a, r in per_arm.items()} for k in next(iter(per_arm.values()))}
    out.update({"parts_arms": info, "op_ns": ops, "op_ns_generic": generic, "floor_counts_verified": not bad,
                "floor_count_mismatches": bad,
                "parts_machine": {"cpu": cpu_name(), "python": sys.version.split()[0], "numpy": np.__version__,
                                  "numba": numba.__version__}})
    return out


LABELS = {"plant_stage": "plant RK4 stage (`accelerations`)", "friction": "· of which friction",
          "rigid_body": "· of which rigid-body dynamics (by difference)", "faults": "fault torques, after onset",
          "references": "references q_d, dq_d, ddq_d", "rbf": "module: RBF bases f, g",
          "local_model": "module: local model f_i (by difference)",
          "module_rest": "module: rest of `joint_step` (by difference)", "joint_step": "module: `joint_step` whole",
          "recording": "recording (`_record`)", "integrator": "RK4 combinations, copies and checks (the loop's own)",
          "sensors_realistic": "sensors, realistic preset (not in this ideal loop)"}
SUBPARTS = ("friction", "rigid_body", "rbf", "local_model", "module_rest")     # inside a row of the sum


def _label(k: str) -> str:
    if k.startswith("observer_"):
        return f"module: observer `{k[9:]}` (by difference)"
    if k.startswith("controller_"):
        return f"module: controller `{k[11:]}` (by difference)"
    return LABELS[k]


def _counts_text(c: dict | None) -> str:
    if c is None:
        return "—"
    trans = ", ".join(f"{c[t]:.3g} {t}" for t in PRICED if c.get(t))
    flops = f"{max(c.get('mul', 0), c.get('add', 0)):.4g} fma" + (f", {c['div']:.3g} div" if c.get("div") else "")
    return f"{trans}; {flops}" if trans else flops


def _f(v, fmt=".3g") -> str:
    return "—" if v is None else format(v, fmt)


def table(r: dict) -> str:
    """The markdown of ``measure()``'s result."""
    m = r["parts_machine"]
    lines = [f"Machine: {m['cpu']}, Python {m['python']}, numpy {m['numpy']}, numba {m['numba']}.", "",
             "| arm | loop ns per step | sum of the parts | in context (loop − parts) | floor ns per step | "
             "loop / floor |", "|---|---|---|---|---|---|"]
    for a in r["parts"]:
        lines.append(f"| {a} | {r['loop_ns_per_step'][a]:.0f} | {r['sum_of_parts_ns_per_step'][a]:.0f} | "
                     f"{r['in_context_ns_per_step'][a]:.0f} | {_f(r['floor_ns_per_step'][a], '.0f')} | "
                     f"{_f(r['loop_over_floor'][a], '.2f')} |")
    for a, info in r["parts_arms"].items():
        loop = r["loop_ns_per_step"][a]
        lines += ["", f"### {a}: {info['joints']} joints, {info['plant']}, {loop:.0f} ns per plant step", "",
                  "| part | ns per call | calls per step | ns per step | share | floor ns per call | × floor | "
                  "floor per step: counts |", "|---|---|---|---|---|---|---|---|"]
        for k, v in r["parts"][a].items():
            fc = r["floor_ns_per_call"][a][k]
            lines.append(f"| {_label(k)} | {v:.1f} | {r['parts_calls_per_step'][a][k]:.3g} | "
                         f"{r['parts_ns_per_step'][a][k]:.1f} | {100 * r['parts_share_of_step'][a][k]:.1f} % | "
                         f"{_f(fc, '.1f')} | {_f(None if not fc else v / fc, '.2f')} | "
                         f"{_counts_text(r['floor_counts_per_step'][a][k])} |")
        rest = r["in_context_ns_per_step"][a]
        lines.append(f"| in context: the loop's time beyond its parts timed alone | | | {rest:.1f} | "
                     f"{100 * rest / loop:.1f} % | | | |")
        lines.append(f"| whole loop ({info['duration_s']:g} s run, best of the rounds) | | | {loop:.1f} | 100 % "
                     "| | | |")
    ops = r["op_ns"]
    names = [k for k in (*PRICED, "div", "fma") if any(k in o for o in ops.values())]
    lines += ["", "| ns per call | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    lines += [f"| {a} | " + " | ".join(f"{o[k]:.2f}" for k in names) + " |" for a, o in ops.items()]
    lines.append("| fixed ranges | " + " | ".join(f"{r['op_ns_generic'][k]:.2f}" for k in names) + " |")
    lines += ["", "Calls per step: 4 RK4 stages (the faults' share: the steps after onset), the modules and the "
              "references once per control period, recording once per record period; module parts summed over "
              "the joints, their ns per call the mean of the joints; rows marked · or by difference are inside "
              "the row above them or inside `joint_step`, not added again. The sum of the parts: the stage, "
              "faults, references, `joint_step`, recording and the loop's own RK4 work. The floor: the "
              "transcendental calls and the max(multiplies, adds) fused multiply-adds the math of each part "
              "needs (a sine and cosine of one argument one sincos call), each function priced over the "
              "arguments it gets in that arm's run (last table; fixed ranges where it gets none, and the "
              "Philox rounds of the sensors' noise not counted); transcendental counts checked against the "
              "calls of the timed code: "
              + ("yes." if r["floor_counts_verified"] else "NO: " + "; ".join(r["floor_count_mismatches"]))]
    return "\n".join(lines) + "\n"


class _Parser(argparse.ArgumentParser):
    def error(self, message):            # one line, exit 2
        self.exit(2, f"bench_parts: error: {message}\n")


def main(argv=None) -> int:
    ap = _Parser(description="Per-part cost of dftc's compiled loop and its floor.")
    ap.add_argument("--json", action="store_true", help="print measure()'s dict as JSON")
    ap.add_argument("--repeat", type=int, default=5, help="timing rounds, the best of each part kept (default 5)")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error(f"--repeat: must be a whole number of at least 1, got {args.repeat}")
    r = measure(repeat=args.repeat)
    print(json.dumps(r, indent=2) if args.json else table(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
