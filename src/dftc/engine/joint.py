"""JointModule: the observer and the controller of ONE joint, fed local signals only.

``joint_step`` is what a joint module's processor runs once per sample period: its inputs are that
joint's measured position and velocity, its own reference, its own parameter row and its own
state row, and where its observer reads one, its own sensed output torque. Nothing about any
other joint enters, which is the decentralized structure of the paper (Fig 1). The two labelled
centralized components are handed a value computed outside the module: the oracle's fault
estimate and the computed-torque command, both from engine/central.py.

The module runs its observer (``observe``, with the observers it runs beside it), its controller
(``control``) and then its observer's update (``observe_update``) through dispatchers that
engine/generate.py writes for the registered components; each gets its own blocks of the rows.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from dftc.components import registry
from dftc.components.local_model import U_MAX, f_nominal
from dftc.components.rbf import RBFLayout, rbf_eval, rbf_eval_grid2
from dftc.components.signals import Bases, JointSignals
from dftc.engine import layout as L


@njit(cache=True)
def observe(code, p, x, s, m, b, kf, kg, kpo, kpc, Ts):
    """Replaced by the registered components' dispatch (engine/generate.py)."""
    raise RuntimeError("dftc: the module dispatch is compiled by dftc.engine.generate.loops()")


observe_update = control = observe


@njit(cache=True, inline="always")
def joint_step(p, x, q, dq, qd, dqd, ddqd, tau_s, fa_given, u_given, u_then, u_next, networks, scratch, Ts):
    """One sample of joint i: fault estimate -> torque, limited to the module's torque limit ->
    observer update (the observer sees the torque actually commanded).

    ``p`` and ``x`` are joint i's parameter and state rows (engine/layout.py); ``scratch`` is a
    work row; ``networks`` is Networks.arrays(). ``tau_s`` is the sensed output torque,
    ``fa_given`` / ``u_given`` what the centralized unit hands an oracle observer / a
    computed-torque controller. A module whose sensors lag by d samples pairs each measurement
    with its own command of then: ``u_then`` is the command held while this sample's measurement
    was taken (d = 0: the last one), ``u_next`` the one the next measurement will answer (NaN for
    d = 0: the command issued now). Returns the torque command u_i to hold until the next sample.
    """
    fq, fdq, bf, cg, bg, cpo, bpo, cpc, bpc, g_on_f_axis = networks
    fa_last = x[L.FA_HAT]
    x[L.U] = u_then
    kf = fq.shape[0] * fdq.shape[0]
    kg = cg.shape[0]
    kpo = cpo.shape[0]
    kpc = cpc.shape[0]
    sig_f = scratch[0:kf]
    sig_g = scratch[kf:kf + kg]
    sig_po = scratch[kf + kg:kf + kg + kpo]
    sig_pc = scratch[kf + kg + kpo:kf + kg + kpo + kpc]
    rbf_eval_grid2(fq, fdq, bf, q, dq, sig_f, sig_g, g_on_f_axis)
    if not g_on_f_axis:
        rbf_eval(cg, bg, q, 0.0, sig_g)
    m = p[L.MODEL_START:L.MODEL_END]
    f_nom = f_nominal(m, q, dq)
    b = Bases(sig_f, sig_g, sig_po, cpo, bpo, sig_pc, cpc, bpc)
    s = JointSignals(q, dq, qd, dqd, ddqd, tau_s, fa_given, u_then, fa_last, np.nan, f_nom)
    obs = int(p[L.OBS_LEVEL])
    fa_hat = observe(obs, p, x, s, m, b, kf, kg, kpo, kpc, Ts)
    sc = JointSignals(q, dq, qd, dqd, ddqd, tau_s, u_given, u_then, fa_last, fa_hat, f_nom)
    u = control(int(p[L.CTRL_KIND]), p, x, sc, m, b, kf, kg, kpo, kpc, Ts)
    u = min(max(u, -m[U_MAX]), m[U_MAX])   # the module's actuator limit (inf: none)
    so = JointSignals(q, dq, qd, dqd, ddqd, tau_s, fa_given, u_then, fa_last, fa_hat, f_nom)
    observe_update(obs, p, x, so, m, b, u if u_next != u_next else u_next, kf, kg, kpo, kpc, Ts)
    x[L.U] = u
    x[L.FA_HAT] = fa_hat
    return u


@dataclass(frozen=True)
class Networks:
    """The RBF layouts every joint module uses (one parameter set for all)."""

    f: RBFLayout    # inputs (q_i, dq_i), Eqs (11), (42); a tensor grid
    g: RBFLayout    # input q_i, Eqs (12), (43)
    p_obs: RBFLayout  # input |e_i2|, Eq (16)
    p_ctrl: RBFLayout  # input |s_iv|, Eq (47)

    def __post_init__(self):
        if len(self.f.axes) != 2:
            raise ValueError("networks.f: must be a tensor grid over (q, dq) (RBFLayout.grid with two ranges)")

    def arrays(self):
        """What joint_step takes: f as its grid axes (q, dq) and widths, (centres, widths) of g, p_obs,
        p_ctrl, and whether g is f's q axis (decided once here, not at every step)."""
        return (self.f.axes[0], self.f.axes[1], self.f.inv_two_b2, self.g.centres, self.g.inv_two_b2,
                self.p_obs.centres, self.p_obs.inv_two_b2, self.p_ctrl.centres, self.p_ctrl.inv_two_b2,
                self.g.is_axis_of(self.f, 0))

    @property
    def state_width(self) -> int:
        """A module's state row for the components registered now (engine/layout.py)."""
        from dftc.engine.generate import loops
        return loops().layout.state_width(self.sizes)

    @property
    def sizes(self) -> dict:
        """Each network's number of basis functions (its weights per component that learns it)."""
        return {"f": self.f.size, "g": self.g.size, "p_observer": self.p_obs.size, "p_controller": self.p_ctrl.size}

    @property
    def scratch_width(self) -> int:
        return self.f.size + self.g.size + self.p_obs.size + self.p_ctrl.size


class JointModule:
    """Python handle on one joint module: parameters fixed at construction, state inside.

    >>> jm = JointModule(params_row, networks, Ts=1e-4)    # doctest: +SKIP
    >>> u = jm.step(q, dq, qd, dqd, ddqd)                   # doctest: +SKIP
    """

    def __init__(self, params: np.ndarray, networks: Networks, Ts: float):
        self.params = np.ascontiguousarray(params, dtype=np.float64)
        self.networks = networks
        self.Ts = float(Ts)
        self._arrays = networks.arrays()
        from dftc.engine.generate import loops
        self._loops = loops()
        self.state = np.zeros(networks.state_width)
        self._scratch = np.zeros(networks.scratch_width)
        obs = registry.components("observer")[int(self.params[L.OBS_LEVEL])]
        ctrl = registry.components("controller")[int(self.params[L.CTRL_KIND])]
        needs = (obs.needs_torque_sensor, obs.centre == "fault", ctrl.centre == "torque")
        self._needs = needs if any(needs) else ()

    def reset(self, q0: float, dq0: float) -> None:
        """Zero the weights and integrals; start each component's states at their declared values."""
        self.state[:] = 0.0
        initial_state(self._loops.layout, self.state, q0, dq0)

    def step(self, q: float, dq: float, qd: float, dqd: float, ddqd: float, tau_s: float | None = None,
             fa_given: float | None = None, u_given: float | None = None) -> float:
        """Run one sample with this joint's own signals; returns the torque command.

        ``tau_s``: the sensed output torque (needed at observer level torque_sensor); ``fa_given``:
        the centralized oracle's estimate (level oracle); ``u_given``: the centralized
        computed-torque command (controller kind computed_torque)."""
        if self._needs and None in (tau_s if self._needs[0] else 0.0, fa_given if self._needs[1] else 0.0,
                                    u_given if self._needs[2] else 0.0):
            raise ValueError("JointModule.step: this module's observer level or controller needs "
                             + ", ".join(w for w, need in zip(("tau_s", "fa_given", "u_given"), self._needs) if need)
                             + " at every step")
        return self._loops.joint_step(self.params, self.state, q, dq, qd, dqd, ddqd, tau_s or 0.0, fa_given or 0.0,
                                      u_given or 0.0, self.state[L.U], np.nan, self._arrays, self._scratch, self.Ts)

    @property
    def fault_estimate(self) -> float:
        return float(self.state[L.FA_HAT])


def initial_state(layout, row: np.ndarray, q0: float, dq0: float) -> None:
    """Each component's declared initial states into a module's state row (the rest stays as is)."""
    for c in layout.components:
        for name, v in c.initial.items():
            row[layout.state_column(c.kind, c.name, name)] = q0 if v == "q" else dq0 if v == "dq" else v
