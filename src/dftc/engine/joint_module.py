"""JointModule: one joint module driven from Python, sample by sample, through the compiled step."""
from __future__ import annotations

import numpy as np

from dftc.components import registry
from dftc.engine import layout as L
from dftc.engine.generate import loops
from dftc.engine.joint import bases_of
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
        self.params = np.ascontiguousarray(params, dtype=np.float64)
        self.networks = networks
        self.Ts = float(Ts)
        self._arrays = networks.arrays()
        self._loops = loops()
        self.state = np.zeros(networks.state_width)
        self._scratch = np.zeros(networks.scratch_width)
        self._bases = bases_of(self._arrays, self._scratch)
        obs = registry.components("observer")[int(self.params[L.OBS_LEVEL])]
        ctrl = registry.components("controller")[int(self.params[L.CTRL_KIND])]
        needs = (obs.needs_torque_sensor, obs.centre == "fault", ctrl.centre == "torque")
        self._needs = needs if any(needs) else ()

    def reset(self, q0: float, dq0: float) -> None:
        """Zero the weights and integrals; start each component's states at their declared values."""
        self.state[:] = 0.0
        self._loops.layout.initial_state(self.state, q0, dq0)

    def step(self, q: float, dq: float, qd: float, dqd: float, ddqd: float, tau_s: float | None = None,
             fa_given: float | None = None, u_given: float | None = None) -> float:
        """Run one sample with this joint's own signals; returns the torque command [N m].

        ``tau_s``: the sensed output torque (needed at observer level torque_sensor); ``fa_given``:
        the centralized oracle's estimate (level oracle); ``u_given``: the centralized
        computed-torque command (controller kind computed_torque)."""
        if self._needs and None in (tau_s if self._needs[0] else 0.0, fa_given if self._needs[1] else 0.0,
                                    u_given if self._needs[2] else 0.0):
            raise ValueError("JointModule.step: this module's observer level or controller needs "
                             + ", ".join(w for w, need in zip(("tau_s", "fa_given", "u_given"), self._needs) if need)
                             + " at every step")
        return self._loops.joint_step_scalars(self.params, self.state, float(q), float(dq), float(qd), float(dqd),
                                              float(ddqd), float(tau_s or 0.0), float(fa_given or 0.0),
                                              float(u_given or 0.0), float(self.state[L.U]), self._arrays,
                                              self._bases, self.Ts)

    @property
    def fault_estimate(self) -> float:
        return float(self.state[L.FA_HAT])
