"""Joint and link modules, and their assembly into a serial chain.

A reconfigurable arm is a sequence of modules from the base outwards: a joint module (an
actuated revolute joint: axis, rotor inertia and gear ratio, friction of Eq 63, torque limit),
then one or more link modules rigidly attached to its output, then the next joint module, and
so on. Link modules in a row are one rigid body (their masses and inertias are merged).

Frames: a joint module's frame is placed at the end of the link before it (or at the base
placement), rotated by that link's ``twist``; the joint turns about ``axis`` in that frame, and
the link modules after it are expressed in it. A link module reaches from its start to its end
by ``offset`` (its end is where the next module attaches); ``com`` and ``inertia`` are
given in its own start frame, its end frame is rotated by ``twist`` (roll-pitch-yaw).

The rotor inertia J_m seen through a gear of ratio N adds N^2 J_m to the joint's diagonal of
M(q) (the armature). Friction is given at the joint output, as in Eq (63).

``assemble`` builds the mechanics (a Chain); a joint module's friction and torque limit are joint
properties of the scenario, read by the plant and by the module's own controller.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .chain import Chain, Link
from .rigid import CompositeBody, Frame


@dataclass(frozen=True)
class JointSpec:
    """The mechanics of an actuated revolute joint module (its friction and torque limit are
    joint properties of the scenario, which the plant and the module's controller read)."""

    axis: tuple = (0.0, 0.0, 1.0)
    rotor_inertia: float = 0.0        # J_m, motor side [kg m^2]
    gear_ratio: float = 1.0           # N (output turns once per N motor turns)

    @property
    def armature(self) -> float:
        """Reflected rotor inertia N^2 J_m [kg m^2]."""
        return self.gear_ratio ** 2 * self.rotor_inertia


@dataclass(frozen=True)
class LinkSpec:
    """A rigid link module."""

    offset: tuple                     # start -> end, in the start frame [m]
    mass: float                       # [kg]
    com: tuple = (0.0, 0.0, 0.0)      # in the start frame [m]
    inertia: tuple = (0.0, 0.0, 0.0)  # about the com, start-frame axes: principal (3,) or (3, 3)
    twist: tuple = (0.0, 0.0, 0.0)    # roll-pitch-yaw of the end frame in the start frame [rad]


class AssemblyError(ValueError):
    """Modules that do not form a chain; the message names the module."""


def _inertia(value, where: str) -> np.ndarray:
    a = np.array(value, dtype=float)
    if a.shape == (3,):
        return np.diag(a)
    if a.shape == (3, 3):
        return a
    raise AssemblyError(f"{where}.inertia: expected 3 principal moments or a 3x3 matrix, got shape {a.shape}")


def assemble(modules: list, gravity=(0.0, 0.0, -9.81), base_xyz=(0.0, 0.0, 0.0),
             base_rpy=(0.0, 0.0, 0.0), name: str = "modules") -> Chain:
    """The serial chain of a module sequence.

    ``modules`` alternates JointSpec and one or more LinkSpec, starting with a joint and
    ending with a link.
    """
    if not modules:
        raise AssemblyError("modules: expected at least one joint module and one link module")
    if not isinstance(modules[0], JointSpec):
        raise AssemblyError("modules[0]: the first module must be a joint module (kind = \"joint\")")
    if not isinstance(modules[-1], LinkSpec):
        raise AssemblyError(f"modules[{len(modules) - 1}]: the last module must be a link module (kind = \"link\")")
    links: list[Link] = []
    place = Frame.from_origin(np.asarray(base_xyz, dtype=float), np.asarray(base_rpy, dtype=float))
    k = 0
    while k < len(modules):
        j = modules[k]
        if not isinstance(j, JointSpec):
            raise AssemblyError(f"modules[{k}]: expected a joint module here")
        k += 1
        if k >= len(modules) or not isinstance(modules[k], LinkSpec):
            raise AssemblyError(f"modules[{k - 1}]: a joint module must be followed by a link module")
        body = CompositeBody()
        start = Frame.identity()        # the current link module's start frame, in the joint frame
        parts = []
        while k < len(modules) and isinstance(modules[k], LinkSpec):
            lk = modules[k]
            if not (math.isfinite(lk.mass) and lk.mass >= 0.0):
                raise AssemblyError(f"modules[{k}].mass: must be >= 0, got {lk.mass!r}")
            parts.append((np.asarray(lk.com, dtype=float), _inertia(lk.inertia, f"modules[{k}]")))
            body.add(lk.mass, parts[-1][0], parts[-1][1], start)
            start = start.compose(Frame.from_origin(np.asarray(lk.offset, dtype=float),
                                                    np.asarray(lk.twist, dtype=float)))
            k += 1
        if not body.mass > 0.0:
            raise AssemblyError(f"modules: the links after joint module {len(links) + 1} have no mass")
        # one link module keeps its own numbers, untouched by the merge arithmetic
        com, Ic = parts[0] if len(parts) == 1 else body.com_and_inertia()
        try:
            links.append(Link(origin_xyz=place.p, origin_rpy=place.rpy_angles(), axis=np.asarray(j.axis, dtype=float),
                              mass=body.mass, com=com, inertia=Ic, armature=j.armature))
        except ValueError as exc:
            raise AssemblyError(f"modules: joint module {len(links) + 1}: {exc}") from None
        place = start
    return Chain(links=tuple(links), gravity=np.array(gravity, dtype=float), name=name)
