"""An actuator dead zone as a dftc fault component: no torque below a width, the command less the
width beyond it. It acts on the command (like loss_of_effectiveness), before any added fault.

    [[faults]]
    joint = 2
    onset = 6.0
    kind = "dead_zone"
    width = 5.0
"""
import numpy as np
from numba import njit

import dftc

WIDTH = 0


@njit(cache=True, inline="always")
def dead_zone(p, x, k, prog, t, s, q, dq, tau):
    """The torque delivered for the torque ``tau`` before this fault."""
    if abs(tau) <= p[WIDTH]:
        return 0.0
    return tau - p[WIDTH] * np.sign(tau)


COMPONENT = dftc.Component(
    name="dead_zone", kind="fault", step=dead_zone, acts_on="command",
    params=(dftc.Param("width", 1.0, "width [N m] of the band of commands that deliver nothing", lo=0.0, hi=1e12,
                       required=True),),
    doc="no torque for |u| <= width, u - width sgn(u) beyond")
COMPONENTS = [COMPONENT]
