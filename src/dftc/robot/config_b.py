"""Configuration B: a 4-DOF spatial serial chain.

The paper shows configuration B but prints no kinematic or inertial
parameters, so the chain below is a reconstruction with physically
consistent, plausible values for a modular arm of that size.
"""

from __future__ import annotations

import numpy as np

from .chain import Chain, Link

__all__ = ["config_b_chain", "rod_inertia", "cylinder_inertia"]

#: Radius used for the rotational inertia of the slender links [m].
ROD_RADIUS = 0.03
#: Radius used for the base column (link 1) [m].
COLUMN_RADIUS = 0.05


def cylinder_inertia(mass: float, length: float, radius: float, axis: int) -> np.ndarray:
    """Solid cylinder about its com: m r²/2 about its axis, m (3 r² + l²)/12 about the others."""
    transverse = mass * (3.0 * radius**2 + length**2) / 12.0
    inertia = np.full(3, transverse)
    inertia[axis] = 0.5 * mass * radius**2
    return np.diag(inertia)


def rod_inertia(mass: float, length: float, axis: int, radius: float = ROD_RADIUS) -> np.ndarray:
    """Slender rod of finite radius (a :func:`cylinder_inertia` with ``radius``)."""
    return cylinder_inertia(mass, length, radius, axis)


def config_b_chain() -> Chain:
    """4-DOF spatial arm (yaw, pitch, pitch, yaw), reconstructed parameters.

    The paper prints no parameters for configuration B; these are chosen to
    be physically consistent.  All joint frames have zero roll-pitch-yaw
    relative to their parent, so at q = 0 every frame is parallel to the base.
    Gravity is (0, 0, -9.8) m/s².

    - Joint 1 (base yaw): origin (0, 0, 0), axis z.  Link 1 (column):
      mass 3.0 kg, length 0.2 m along +z, com (0, 0, 0.1), solid cylinder of
      radius 0.05 m: diag(0.011875, 0.011875, 0.00375) kg m²
      (m (3 r² + l²)/12 about x and y, m r²/2 about z).
    - Joint 2 (shoulder pitch): origin (0, 0, 0.2), axis y.  Link 2 (upper
      arm, along +x at q = 0): mass 2.5 kg, length 0.3 m, com (0.15, 0, 0),
      rod of radius 0.03 m: diag(0.001125, 0.0193125, 0.0193125) kg m².
    - Joint 3 (elbow pitch): origin (0.3, 0, 0), axis y.  Link 3 (forearm,
      along +x): mass 2.0 kg, length 0.25 m, com (0.125, 0, 0), rod of radius
      0.03 m: diag(0.0009, 0.010866..., 0.010866...) kg m²
      (2.0 (3·0.03² + 0.25²)/12 = 0.0108667).
    - Joint 4 (wrist yaw): origin (0.25, 0, 0), axis z.  Link 4 (wrist +
      tool): mass 1.5 kg, com (0.1, 0, 0), inertia diag(0.002, 0.004, 0.004)
      kg m² about the com.
    """
    z3 = np.zeros(3)
    ex = np.array([1.0, 0.0, 0.0])
    ey = np.array([0.0, 1.0, 0.0])
    ez = np.array([0.0, 0.0, 1.0])
    links = (
        Link(
            origin_xyz=z3,
            origin_rpy=z3,
            axis=ez,
            mass=3.0,
            com=np.array([0.0, 0.0, 0.1]),
            inertia=cylinder_inertia(3.0, 0.2, COLUMN_RADIUS, axis=2),
        ),
        Link(
            origin_xyz=np.array([0.0, 0.0, 0.2]),
            origin_rpy=z3,
            axis=ey,
            mass=2.5,
            com=np.array([0.15, 0.0, 0.0]),
            inertia=rod_inertia(2.5, 0.3, axis=0),
        ),
        Link(
            origin_xyz=0.3 * ex,
            origin_rpy=z3,
            axis=ey,
            mass=2.0,
            com=np.array([0.125, 0.0, 0.0]),
            inertia=rod_inertia(2.0, 0.25, axis=0),
        ),
        Link(
            origin_xyz=0.25 * ex,
            origin_rpy=z3,
            axis=ez,
            mass=1.5,
            com=np.array([0.1, 0.0, 0.0]),
            inertia=np.diag([0.002, 0.004, 0.004]),
        ),
    )
    return Chain(links=links, gravity=np.array([0.0, 0.0, -9.8]), name="config_b")
