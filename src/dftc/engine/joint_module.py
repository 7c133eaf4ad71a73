"""JointModule: one joint module driven from Python, sample by sample, through the compiled step."""
from __future__ import annotations

import numpy as np

from dftc.components import registry
from dftc.components.declare import FAULT_CENTRES
from dftc.engine import layout as L
from dftc.engine.generate import loops
from dftc.engine import joint as J
from dftc.engine.networks import Networks


class JointModule:
    """One joint module driven from Python: parameters fixed at construction, state inside.

    Parameters
    ----------
    params : ndarray
        The module's parameter row (engine/layout.py), e.g. a row of ``build(scenario).params``.
    networks : Networks
        Its RBF layouts (``build(scenario).networks``).
    Ts : float
        The sample period [s].

    Examples
    --------
    >>> b = build(dftc.load("paper_config_a"))               # doctest: +SKIP
    >>> jm = JointModule(b.params[0], b.networks, Ts=1e-4)   # doctest: +SKIP
    >>> jm.reset(0.0, 1.0)                                   # doctest: +SKIP
    >>> u = jm.step(q, dq, qd, dqd, ddqd)                    # doctest: +SKIP
    """

    def __init__(self, params: np.ndarray, networks: Networks, Ts: float):
        self.networks = networks
        self.Ts = float(Ts)
        self._loops = loops()
        self._slots = self._loops.slots(networks.sizes)
        self._buf, self._meta = _pack(np.ascontiguousarray(params, dtype=np.float64), networks)
        self.params = self._buf[self._meta[J.PK_P]:self._meta[J.PK_P + 1]]     # views of the packed module
        self.state = self._buf[self._meta[J.PK_X]:self._meta[J.PK_X + 1]]
        obs = registry.components("observer")[int(self.params[L.OBS_LEVEL])]
        ctrl = registry.components("controller")[int(self.params[L.CTRL_KIND])]
        needs = (obs.needs_torque_sensor, obs.centre in FAULT_CENTRES, ctrl.centre == "torque")
        self._needs = needs if any(needs) else ()

    def reset(self, q0: float, dq0: float) -> None:
        """Zero the weights and integrals; start each component's states at their declared values."""
        self.state[:] = 0.0
        self._loops.layout.initial_state(self.state, q0, dq0)

    def step(self, q: float, dq: float, qd: float, dqd: float, ddqd: float, tau_s: float | None = None,
             fa_given: float | None = None, u_given: float | None = None) -> float:
        """Run one sample with this joint's own signals; returns the torque command [N m].

        ``tau_s``: the sensed output torque (needed at observer level torque_sensor); ``fa_given``:
        the centralized unit's fault value (levels model_based, momentum, truth); ``u_given``: the centralized
        computed-torque command (controller kind computed_torque)."""
        if self._needs and None in (tau_s if self._needs[0] else 0.0, fa_given if self._needs[1] else 0.0,
                                    u_given if self._needs[2] else 0.0):
            raise ValueError("JointModule.step: this module's observer level or controller needs "
                             + ", ".join(w for w, need in zip(("tau_s", "fa_given", "u_given"), self._needs) if need)
                             + " at every step")
        return self._loops.joint_step_packed(self._buf, self._meta, float(q), float(dq), float(qd), float(dqd),
                                             float(ddqd), float(tau_s or 0.0), float(fa_given or 0.0),
                                             float(u_given or 0.0), self.Ts, *self._slots)

    @property
    def fault_estimate(self) -> float:
        return float(self.state[L.FA_HAT])


def _pack(params: np.ndarray, networks: Networks) -> tuple[np.ndarray, np.ndarray]:
    """The module in one array (its parameter row, a zero state row, the RBF work rows, then the
    networks) and the offsets joint.joint_step_packed reads it by."""
    fq, fdq, bf, cg, bg, cpo, bpo, cpc, bpc, g_on_f = networks.arrays()
    blocks = [params, np.zeros(networks.state_width), np.zeros(networks.scratch_width), fq, fdq, bf, cg, bg, cpo,
              bpo, cpc, bpc]
    meta = np.zeros(J.PK_LEN, dtype=np.int64)
    at = 0
    for k, a in enumerate(blocks):
        meta[2 * k], meta[2 * k + 1] = at, at + a.size
        at += a.size
    meta[J.PK_CG_D], meta[J.PK_CPO_D], meta[J.PK_CPC_D] = cg.shape[1], cpo.shape[1], cpc.shape[1]
    meta[J.PK_G_ON_F] = int(bool(g_on_f))
    return np.concatenate([np.ascontiguousarray(a, dtype=np.float64).ravel() for a in blocks]), meta
