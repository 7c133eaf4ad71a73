"""Load a serial arm of revolute joints from a URDF file into a :class:`~dftc.robot.chain.Chain`.

Only the rigid-body model is read: links' ``<inertial>`` and joints' ``type``,
``<parent>``, ``<child>``, ``<origin>``, ``<axis>`` and ``<limit>``.
``<visual>``, ``<collision>``, ``<transmission>``, ``<gazebo>``, materials and
meshes are ignored; nothing is evaluated and nothing is fetched.

Reduction rules (the same rigid bodies as Pinocchio's ``buildModelFromUrdf``
followed by ``buildReducedModel`` with the joints off the arm locked at 0):

* The root is the one link that is no joint's child.  The arm is the path of
  joints from the root to ``tip_link``; without ``tip_link`` the path follows
  the moving joints from the root for as long as they do not branch and ends
  at the child link of the last one.
* ``revolute`` and ``continuous`` joints on the path become
  :class:`~dftc.robot.chain.Link` objects.  A ``prismatic``, ``floating`` or
  ``planar`` joint on the path is an error.
* Every other joint (fixed joints, joints off the path, joints after the tip
  such as gripper fingers, whatever their type) is locked at position 0: the
  links it carries are welded to the moving body they hang from, their masses,
  centres of mass and inertias combined (parallel-axis theorem) in that body's
  frame, and the placements are composed so that each moving joint's origin is
  expressed in the frame of the body it moves relative to.  Everything welded
  to the root belongs to the fixed base and is dropped; the first joint's
  origin and the gravity vector are expressed in the root link frame.
* A moving body whose combined mass is zero, or whose inertia is not positive
  definite or violates the triangle inequality, is an error unless
  ``min_mass`` / ``min_inertia`` lift it.

Every problem raises :class:`UrdfError` (a :class:`ValueError`) with a
one-line message naming the element: a file that is not a regular file, is
larger than :data:`MAX_BYTES` or is not UTF-8 text; malformed XML; a
``<!DOCTYPE>`` (entity declarations are refused, never expanded or fetched);
a number that is not finite or exceeds its bound (:data:`MAX_LENGTH` m,
:data:`MAX_MASS` kg, :data:`MAX_INERTIA` kg m^2, :data:`MAX_ANGLE` rad,
:data:`MAX_NUMBER`); on a moving joint of the arm, an ``effort`` or
``velocity`` limit that is not a finite number > 0 (a missing one means no
limit) or ``lower > upper``.
"""

from __future__ import annotations

from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np

from .chain import Chain, Link
from .rigid import CompositeBody as _Body
from .urdf_parse import (  # noqa: F401  (the bounds and checks, importable from here)
    LOCKABLE_TYPES, MAX_ANGLE, MAX_BYTES, MAX_INERTIA, MAX_LENGTH, MAX_MASS, MAX_NUMBER, MOVING_TYPES,
    UrdfError, _JointSpec, _limits, _parse, _read_file,
)
from .urdf_tree import _default_path, _path_to, _tree, _weld

__all__ = [
    "UrdfError",
    "UrdfArm",
    "load_urdf",
    "SHIPPED_URDFS",
    "shipped_urdf",
    "load_shipped",
    "MAX_BYTES",
]


_ROBOTS_DIR = Path(__file__).resolve().parent.parent / "robots"

#: Names of the URDF files shipped in ``dftc/robots`` (see its README.md).
SHIPPED_URDFS: tuple[str, ...] = ("ur5", "panda", "kinova")

# The tip link each shipped arm is loaded at by :func:`load_shipped` (None:
# the default rule).  The Panda's two prismatic fingers branch at the hand.
_SHIPPED_TIPS: dict[str, str | None] = {
    "ur5": None,
    "panda": "panda_hand",
    "kinova": None,
}


@dataclass(frozen=True)
class UrdfArm:
    """A serial arm read from a URDF.

    Attributes
    ----------
    chain : the rigid-body model, one :class:`Link` per moving joint.
    joint_names : the URDF names of the moving joints, base to tip.
    effort_limits : ``<limit effort>`` of each joint [N m], ``inf`` where none.
    velocity_limits : ``<limit velocity>`` of each joint [rad/s], ``inf`` where none.
    position_limits : ``(lower, upper)`` [rad] of each revolute joint with both
        given; ``None`` for continuous joints and where the URDF gives none.
    source : the file the URDF was read from, or ``"<string>"``.
    """

    chain: Chain
    joint_names: tuple[str, ...]
    effort_limits: tuple[float, ...]
    velocity_limits: tuple[float, ...]
    position_limits: tuple[tuple[float, float] | None, ...]
    source: str

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.chain.n


def load_urdf(
    path_or_text: str | PathLike,
    *,
    tip_link: str | None = None,
    gravity=(0.0, 0.0, -9.81),
    name: str | None = None,
    min_mass: float = 0.0,
    min_inertia: float = 0.0,
) -> UrdfArm:
    """Read a URDF (a file path, or the XML text itself) as a serial revolute arm.

    Parameters
    ----------
    path_or_text : a path to a ``.urdf`` file, or a string holding the XML
        (recognised by its first non-blank character being ``<``).
    tip_link : the arm's last link; the links after it (a gripper, tool frames)
        are welded to it.  Needed where moving joints branch.
    gravity : gravitational acceleration in the root link frame [m/s^2].
    name : the chain's name (default: the ``<robot name>``).
    min_mass : floor on every moving body's combined mass [kg].
    min_inertia : added to the diagonal of every moving body's inertia about
        its centre of mass [kg m^2], to accept URDFs with degenerate links.
    """
    if isinstance(path_or_text, PathLike) or not str(path_or_text).lstrip().startswith("<"):
        p = Path(path_or_text)
        text = _read_file(p)
        source = str(p)
    else:
        text = str(path_or_text)
        source = "<string>"
    min_mass = float(min_mass)
    min_inertia = float(min_inertia)
    if not 0.0 <= min_mass <= MAX_MASS:
        raise UrdfError(f"min_mass must be in [0, {MAX_MASS:g}], got {min_mass!r}")
    if not 0.0 <= min_inertia <= MAX_INERTIA:
        raise UrdfError(f"min_inertia must be in [0, {MAX_INERTIA:g}], got {min_inertia!r}")

    robot_name, links, joints = _parse(text, source)
    root, parent_joint, children = _tree(links, joints)
    if tip_link is None:
        path = _default_path(root, children)
    else:
        path = _path_to(tip_link, root, links, parent_joint)
    for j in path:
        if j.type not in MOVING_TYPES and j.type != "fixed":
            raise UrdfError(
                f"joint '{j.name}' on the path from '{root}' to the tip is {j.type}; "
                "only revolute, continuous and fixed joints are allowed there "
                "(pass a tip_link before it)"
            )
    moving = [j for j in path if j.type in MOVING_TYPES]
    if not moving:
        tip = tip_link if tip_link is not None else root
        raise UrdfError(
            f"no revolute or continuous joint between the root link '{root}' and '{tip}'"
        )

    # base: everything welded to the root; gives the first joint's placement
    placement = _weld(root, moving[0], links, children, None)
    link_objs: list[Link] = []
    names, efforts, velocities, positions = [], [], [], []
    for k, j in enumerate(moving):
        nxt = moving[k + 1] if k + 1 < len(moving) else None
        body = _Body()
        next_placement = _weld(j.child, nxt, links, children, body)
        what = f"link '{j.child}' (moved by joint '{j.name}')"
        norm = float(np.linalg.norm(j.axis))
        if not norm > 1e-12:
            raise UrdfError(
                f"joint '{j.name}' <axis xyz> must be a nonzero vector, got {j.axis.tolist()}"
            )
        mass = max(body.mass, min_mass)
        com, inertia = body.com_and_inertia()
        inertia = inertia + min_inertia * np.eye(3)
        if not mass > 0.0:
            raise UrdfError(
                f"{what} has zero mass with all links welded to it; "
                "give it an <inertial> or pass min_mass > 0"
            )
        eig = np.linalg.eigvalsh(inertia)
        if not eig[0] > 0.0:
            raise UrdfError(
                f"{what} inertia is not positive definite (principal moments "
                f"{', '.join(f'{e:.6g}' for e in eig)}); pass min_inertia > 0"
            )
        if eig[2] > eig[0] + eig[1] + 1e-12 * float(np.sum(eig)):
            raise UrdfError(
                f"{what} inertia violates the triangle inequality (principal moments "
                f"{', '.join(f'{e:.6g}' for e in eig)}); pass min_inertia > 0"
            )
        try:
            link_objs.append(
                Link(
                    origin_xyz=placement.p,
                    origin_rpy=placement.rpy_angles(),
                    axis=j.axis,
                    mass=mass,
                    com=com,
                    inertia=inertia,
                )
            )
        except ValueError as exc:
            raise UrdfError(f"{what}: {' '.join(str(exc).split())}") from None
        names.append(j.name)
        e, v, pos = _limits(j)
        efforts.append(e)
        velocities.append(v)
        positions.append(pos)
        placement = next_placement

    g = np.array(gravity, dtype=np.float64)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise UrdfError(f"gravity must be a finite (3,) vector, got {gravity!r}")
    chain = Chain(links=tuple(link_objs), gravity=g, name=name or robot_name or "urdf")
    return UrdfArm(
        chain=chain,
        joint_names=tuple(names),
        effort_limits=tuple(efforts),
        velocity_limits=tuple(velocities),
        position_limits=tuple(positions),
        source=source,
    )


# ---------------------------------------------------------------------------
# Shipped robots
# ---------------------------------------------------------------------------


def shipped_urdf(name: str) -> Path:
    """Path of a URDF shipped with dftc (one of :data:`SHIPPED_URDFS`)."""
    if name not in SHIPPED_URDFS:
        raise UrdfError(f"no shipped URDF '{name}'; shipped are {', '.join(SHIPPED_URDFS)}")
    return _ROBOTS_DIR / f"{name}.urdf"


def load_shipped(name: str, **kwargs) -> UrdfArm:
    """:func:`load_urdf` on a shipped URDF, at its arm's tip link unless ``tip_link`` is given."""
    kwargs.setdefault("tip_link", _SHIPPED_TIPS[name] if name in _SHIPPED_TIPS else None)
    return load_urdf(shipped_urdf(name), **kwargs)
