"""The RBF layouts of a joint module's networks, Eqs (11)-(17) and (42)-(47), as the loop takes them."""
from __future__ import annotations

from dataclasses import dataclass

from dftc.components.rbf import RBFLayout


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
