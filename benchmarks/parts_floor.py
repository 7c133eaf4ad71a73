"""The floor of each part of the loop: the transcendental calls and flops its math needs per call,
derived in comments from the code it runs (``*_count``), and what they cost on this machine
(``floor_ns``)."""
from __future__ import annotations

from collections import Counter

import numpy as np

from dftc.components import registry
from dftc.components.expr import (OP_ADD, OP_ATAN, OP_ATAN2, OP_COS, OP_DIV, OP_EXP, OP_LOG, OP_MUL, OP_POW,
                                  OP_SIN, OP_SQRT, OP_SUB, OP_TAN, OP_TANH)
from dftc.engine import hardware as H
from dftc.engine import layout as L
from dftc.robot.friction import COULOMB, COULOMB_VEL, POS_AMP, STRIBECK, VISCOUS
from dftc.robot.plant import CLOSED_FORM_2LINK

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


def libm_ns(c: Counter | None, ops: dict) -> float | None:
    """What the transcendental calls of counts ``c`` cost on this machine (``ops``, ns per call)."""
    if c is None:
        return None
    return sum(c[k] * ops[k] for k in PRICED if c[k])


def floor_ns(c: Counter | None, ops: dict) -> float | None:
    """What counts ``c`` cost at least on this machine: every transcendental call and division at
    its measured cost (``ops``, ns per call), the multiplies and adds as max(mul, add) fused
    multiply-adds."""
    if c is None:
        return None
    return libm_ns(c, ops) + c["div"] * ops["div"] + max(c["mul"], c["add"]) * ops["fma"]
