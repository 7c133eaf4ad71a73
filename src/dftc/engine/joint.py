"""JointModule: the observer and the controller of ONE joint, fed local signals only.

``joint_step`` is what a joint module's processor runs once per sample period: its inputs are that
joint's measured position and velocity, its own reference, its own parameter row and its own
state row, and where its observer reads one, its own sensed output torque. Nothing about any
other joint enters, which is the decentralized structure of the paper (Fig 1). The components labelled
centralized are handed a value computed outside the module: the model-based fault estimate, the
momentum residual and the computed-torque command (engine/central.py), or the plant's true fault
torque (level truth, engine/loop.py).

The module runs its observer (``observe``, with the observers it runs beside it), its controller
(``control``) and then its observer's update (``observe_update``) through dispatchers that
engine/generate.py writes for the registered components; each gets its own blocks of the rows.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from dftc.components.local_model import U_MAX, f_nominal
from dftc.components.rbf import rbf_eval, rbf_eval_grid2
from dftc.components.signals import Bases, JointSignals
from dftc.engine import layout as L
from dftc.engine.inputs import JointInputs
from dftc.engine.slots import Slots


@njit(cache=True)
def observe(code, p, x, s, m, b, kf, kg, kpo, kpc, Ts, sl):
    """Replaced by the registered components' dispatch (engine/generate.py)."""
    raise RuntimeError("dftc: the module dispatch is compiled by dftc.engine.generate.loops()")


observe_update = control = observe


@njit(cache=True, inline="always")
def bases_of(networks, scratch):
    """The module's RBF bases (Bases): work rows of ``scratch`` that each sample fills, and the
    p networks' centres and widths. Made once per run: the rows are the same memory every sample."""
    fq, fdq, bf, cg, bg, cpo, bpo, cpc, bpc, g_on_f_axis = networks
    kf = fq.shape[0] * fdq.shape[0]
    kg = cg.shape[0]
    kpo = cpo.shape[0]
    kpc = cpc.shape[0]
    return Bases(scratch[0:kf], scratch[kf:kf + kg], scratch[kf + kg:kf + kg + kpo], cpo, bpo,
                 scratch[kf + kg + kpo:kf + kg + kpo + kpc], cpc, bpc)


@njit(cache=True, inline="always")
def fill_bases(networks, b, q, dq):
    """The f and g networks' bases at the joint's (q, dq) into ``b`` (Eqs 13, 14): g from f's q
    axis when it is one, else evaluated itself."""
    fq, fdq, bf, cg, bg, cpo, bpo, cpc, bpc, g_on_f_axis = networks
    rbf_eval_grid2(fq, fdq, bf, q, dq, b.sig_f, b.sig_g, g_on_f_axis)
    if not g_on_f_axis:
        rbf_eval(cg, bg, q, 0.0, b.sig_g)


@njit(cache=True, inline="always")
def joint_step(p, x, inputs, networks, b, Ts, sl):
    """One sample of joint i: fault estimate -> torque, limited to the module's torque limit ->
    observer update (the observer sees the torque actually commanded).

    ``p`` and ``x`` are joint i's parameter and state rows (engine/layout.py); ``networks`` is
    Networks.arrays() and ``b`` its bases (``bases_of``); ``inputs`` (engine/inputs.py
    JointInputs) the joint's own signals: ``tau_s`` is the sensed output torque, ``fa_given`` /
    ``u_given`` what the centralized unit hands a centralized observer / a computed-torque controller.
    A module whose sensors lag by d samples pairs each measurement with its own command of then:
    ``u_then`` is the command held while this sample's measurement was taken (d = 0: the last
    one), ``u_next`` the one the next measurement will answer (NaN for d = 0: the command issued
    now). ``sl`` is the run's engine/slots.py Slots: the user components the dispatch calls through
    slots. Returns the torque command u_i to hold until the next sample.
    """
    q, dq, qd, dqd, ddqd, tau_s, fa_given, u_given, u_then, u_next = inputs
    fa_last = x[L.FA_HAT]
    x[L.U] = u_then
    kf = b.sig_f.shape[0]
    kg = b.sig_g.shape[0]
    kpo = b.sig_po.shape[0]
    kpc = b.sig_pc.shape[0]
    fill_bases(networks, b, q, dq)
    m = p[L.MODEL_START:L.MODEL_END]
    f_nom = f_nominal(m, q, dq)
    s = JointSignals(q, dq, qd, dqd, ddqd, tau_s, fa_given, u_then, fa_last, np.nan, f_nom)
    obs = int(p[L.OBS_LEVEL])
    fa_hat = observe(obs, p, x, s, m, b, kf, kg, kpo, kpc, Ts, sl)
    sc = JointSignals(q, dq, qd, dqd, ddqd, tau_s, u_given, u_then, fa_last, fa_hat, f_nom)
    u = control(int(p[L.CTRL_KIND]), p, x, sc, m, b, kf, kg, kpo, kpc, Ts, sl)
    u = min(max(u, -m[U_MAX]), m[U_MAX])   # the module's actuator limit (inf: none)
    so = JointSignals(q, dq, qd, dqd, ddqd, tau_s, fa_given, u_then, fa_last, fa_hat, f_nom)
    if observe_update(obs, p, x, so, m, b, u if u_next != u_next else u_next, kf, kg, kpo, kpc, Ts, sl) != 0.0:
        u = np.nan       # a user observer's update that raised (engine/slots.py): the run stops here
    x[L.U] = u
    x[L.FA_HAT] = fa_hat
    return u


# the layout of a module packed in one array (JointModule): where each block starts and ends in
# ``buf``, the RBF centres' input counts, and whether g is f's q axis
(PK_P, PK_X, PK_S, PK_FQ, PK_FDQ, PK_BF, PK_CG, PK_BG, PK_CPO, PK_BPO, PK_CPC, PK_BPC) = range(0, 24, 2)
PK_CG_D, PK_CPO_D, PK_CPC_D, PK_G_ON_F = 24, 25, 26, 27
PK_LEN = 28


@njit(cache=True, nogil=True)
def joint_step_packed(buf, meta, q, dq, qd, dqd, ddqd, tau_s, fa_given, u_given, Ts, blocks, runs, weight_start,
                      functions):
    """``joint_step`` for one module packed in ``buf`` (its parameter row, state row, RBF work rows
    and networks, at the offsets ``meta`` gives; no sensor lag), with the fields of its Slots: what
    JointModule.step calls from Python, where handing over arrays costs far less than records."""
    p = buf[meta[PK_P]:meta[PK_P + 1]]
    x = buf[meta[PK_X]:meta[PK_X + 1]]
    cg = buf[meta[PK_CG]:meta[PK_CG + 1]]
    cpo = buf[meta[PK_CPO]:meta[PK_CPO + 1]]
    cpc = buf[meta[PK_CPC]:meta[PK_CPC + 1]]
    networks = (buf[meta[PK_FQ]:meta[PK_FQ + 1]], buf[meta[PK_FDQ]:meta[PK_FDQ + 1]], buf[meta[PK_BF]:meta[PK_BF + 1]],
                cg.reshape((cg.shape[0] // meta[PK_CG_D], meta[PK_CG_D])), buf[meta[PK_BG]:meta[PK_BG + 1]],
                cpo.reshape((cpo.shape[0] // meta[PK_CPO_D], meta[PK_CPO_D])), buf[meta[PK_BPO]:meta[PK_BPO + 1]],
                cpc.reshape((cpc.shape[0] // meta[PK_CPC_D], meta[PK_CPC_D])), buf[meta[PK_BPC]:meta[PK_BPC + 1]],
                meta[PK_G_ON_F] != 0)
    b = bases_of(networks, buf[meta[PK_S]:meta[PK_S + 1]])
    return joint_step(p, x, JointInputs(q, dq, qd, dqd, ddqd, tau_s, fa_given, u_given, x[L.U], np.nan), networks, b,
                      Ts, Slots(blocks, runs, weight_start, functions))
