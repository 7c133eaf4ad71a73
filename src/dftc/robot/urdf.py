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

import math
import xml.etree.ElementTree as ET
from xml.parsers import expat
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np

from dftc.io.schema import ANGLE, INERTIA, LENGTH, MASS, MAX_MAGNITUDE
from dftc.io.textio import one_line, read_text, show
from .chain import Chain, Link
from .rigid import CompositeBody as _Body
from .rigid import Frame as _Frame

__all__ = [
    "UrdfError",
    "UrdfArm",
    "load_urdf",
    "SHIPPED_URDFS",
    "shipped_urdf",
    "load_shipped",
    "MAX_BYTES",
]

#: Largest URDF accepted, in bytes (as a file or as text), checked before reading;
#: the shipped arms are 10-15 kB.
MAX_BYTES = 1 << 20

# Bounds on the numbers of a URDF, those of a scenario (io/schema.py), so that no product of them
# overflows while the links are combined: lengths [m], masses [kg], inertias [kg m^2], angles
# [rad], and every other number (axis components, limits).
MAX_LENGTH, MAX_MASS, MAX_INERTIA, MAX_ANGLE, MAX_NUMBER = LENGTH, MASS, INERTIA, ANGLE, MAX_MAGNITUDE

MOVING_TYPES = ("revolute", "continuous")
LOCKABLE_TYPES = ("fixed", "revolute", "continuous", "prismatic", "floating", "planar")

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


class UrdfError(ValueError):
    """A URDF that cannot be read as a serial arm of revolute joints (a one-line message)."""

    def __init__(self, message: str):
        super().__init__(one_line(message))   # names and values come from the file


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


# ---------------------------------------------------------------------------
# Rigid transforms and inertias
# ---------------------------------------------------------------------------


# ---------------------------------------------------------------------------
# XML reading
# ---------------------------------------------------------------------------


class _JointSpec:
    __slots__ = ("name", "type", "parent", "child", "origin", "axis", "limit")

    def __init__(self, name, type_, parent, child, origin, axis, limit):
        self.name = name
        self.type = type_
        self.parent = parent
        self.child = child
        self.origin = origin
        self.axis = axis
        self.limit = limit


def _floats(
    text: str | None, count: int, what: str, default: tuple[float, ...], bound: float = MAX_NUMBER
) -> np.ndarray:
    if text is None:
        return np.array(default, dtype=np.float64)
    parts = text.split()
    try:
        values = [float(s) for s in parts]
    except ValueError:
        raise UrdfError(f"{what} must be {count} numbers, got {show(text)}") from None
    if len(values) != count:
        raise UrdfError(f"{what} must be {count} numbers, got {show(text)}")
    arr = np.array(values, dtype=np.float64)
    if not np.all(np.abs(arr) <= bound):  # also refuses inf and nan
        raise UrdfError(f"{what} must be finite numbers of magnitude <= {bound:g}, got {show(text)}")
    return arr


def _float_attr(
    elem: ET.Element, attr: str, what: str, default: float | None, bound: float = math.inf
) -> float | None:
    """A number attribute; nan is refused, and so is a magnitude above ``bound``."""
    text = elem.get(attr)
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError:
        raise UrdfError(f"{what} {attr}= must be a number, got {show(text)}") from None
    if math.isnan(value):
        raise UrdfError(f"{what} {attr}= must be a number, got {show(text)}")
    if not abs(value) <= bound:
        raise UrdfError(f"{what} {attr}= must be finite, of magnitude <= {bound:g}, got {show(text)}")
    return value


def _origin(elem: ET.Element, what: str) -> _Frame:
    o = elem.find("origin")
    if o is None:
        return _Frame.identity()
    xyz = _floats(o.get("xyz"), 3, f"{what} <origin xyz>", (0.0, 0.0, 0.0), MAX_LENGTH)
    rpy = _floats(o.get("rpy"), 3, f"{what} <origin rpy>", (0.0, 0.0, 0.0), MAX_ANGLE)
    return _Frame.from_origin(xyz, rpy)


def _read_inertial(link: ET.Element, name: str):
    """(mass, com, inertia about the com in the link frame) of one link."""
    inertial = link.find("inertial")
    what = f"link '{name}'"
    if inertial is None:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    mass_el = inertial.find("mass")
    mass = 0.0 if mass_el is None else _float_attr(mass_el, "value", f"{what} <mass>", 0.0, MAX_MASS)
    if not mass >= 0.0:
        raise UrdfError(f"{what} <mass value> must be >= 0, got {mass!r}")
    frame = _origin(inertial, f"{what} <inertial>")
    I = np.zeros((3, 3))
    inertia_el = inertial.find("inertia")
    if inertia_el is not None:
        vals = {}
        for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
            vals[key] = _float_attr(inertia_el, key, f"{what} <inertia>", 0.0, MAX_INERTIA)
        I = np.array(
            [
                [vals["ixx"], vals["ixy"], vals["ixz"]],
                [vals["ixy"], vals["iyy"], vals["iyz"]],
                [vals["ixz"], vals["iyz"], vals["izz"]],
            ]
        )
    # inertia given in the inertial frame: rotate it into the link frame
    inertia = frame.R @ I @ frame.R.T
    return float(mass), frame.p.copy(), 0.5 * (inertia + inertia.T)


def _read_joint(elem: ET.Element) -> _JointSpec:
    name = elem.get("name")
    if not name:
        raise UrdfError("a <joint> has no name= attribute")
    what = f"joint '{name}'"
    type_ = elem.get("type")
    if type_ not in LOCKABLE_TYPES:
        raise UrdfError(
            f"{what} has type {type_!r}; allowed URDF joint types are {', '.join(LOCKABLE_TYPES)}"
        )
    ends = {}
    for tag in ("parent", "child"):
        el = elem.find(tag)
        if el is None or not el.get("link"):
            raise UrdfError(f"{what} needs a <{tag} link=\"...\"/> element")
        ends[tag] = el.get("link")
    axis_el = elem.find("axis")
    axis = _floats(
        None if axis_el is None else axis_el.get("xyz"), 3, f"{what} <axis xyz>", (1.0, 0.0, 0.0)
    )
    limit = {}
    limit_el = elem.find("limit")
    if limit_el is not None:
        for key in ("lower", "upper", "effort", "velocity"):
            v = _float_attr(limit_el, key, f"{what} <limit>", None)  # checked where used (_limits)
            if v is not None:
                limit[key] = v
    return _JointSpec(name, type_, ends["parent"], ends["child"], _origin(elem, what), axis, limit)


def _read_file(p: Path) -> str:
    """The text of a URDF file: a regular file of at most MAX_BYTES, UTF-8 (checked before reading)."""
    try:
        return read_text(p, "URDF", MAX_BYTES)
    except OSError as exc:
        raise UrdfError(f"cannot read URDF file {show(str(p), 200)}: {exc.strerror or exc}") from None
    except ValueError as exc:  # not a regular file, too large, not UTF-8
        raise UrdfError(f"URDF file {show(str(p), 200)}: {exc}") from None


def _refuse_doctype(text: str, source: str) -> None:
    """Refuse a document type declaration before ElementTree sees the text.

    URDF needs no DTD; refusing it refuses every entity declaration, so no
    entity is ever expanded (exponential or quadratic blow-up) or fetched.
    """

    def refuse(*_args):
        raise UrdfError(
            f"URDF in {source} has a <!DOCTYPE> declaration; DTDs and entities are not allowed"
        )

    parser = expat.ParserCreate()
    parser.StartDoctypeDeclHandler = refuse
    parser.EntityDeclHandler = refuse
    try:
        parser.Parse(text, True)
    except expat.ExpatError:
        pass  # reported with its position by the ElementTree parse


def _parse(text: str, source: str):
    if len(text) > MAX_BYTES:
        raise UrdfError(f"URDF text is {len(text)} characters long (allowed: at most {MAX_BYTES})")
    if "\x00" in text:  # not XML; the parser would stop reading there
        raise UrdfError(
            f"URDF in {source} holds a NUL character at offset {text.index(chr(0))} "
            "(binary, or UTF-16/32 text? URDF must be UTF-8)"
        )
    _refuse_doctype(text, source)
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        msg = " ".join(str(exc).split())
        line_no, col = getattr(exc, "position", (0, 0))
        lines = text.splitlines()
        near = ""
        if 1 <= line_no <= len(lines):
            snippet = " ".join(lines[line_no - 1][max(0, col - 40) : col + 20].split())
            if snippet:
                near = f" near {snippet!r}"
        raise UrdfError(f"malformed URDF XML in {source}: {msg}{near}") from None
    if root.tag != "robot":
        raise UrdfError(f"URDF root element must be <robot>, got <{root.tag}> in {source}")
    links: dict[str, tuple] = {}
    for el in root.findall("link"):
        name = el.get("name")
        if not name:
            raise UrdfError("a <link> has no name= attribute")
        if name in links:
            raise UrdfError(f"link '{name}' is defined twice; link names must be unique")
        links[name] = _read_inertial(el, name)
    joints: dict[str, _JointSpec] = {}
    for el in root.findall("joint"):
        j = _read_joint(el)
        if j.name in joints:
            raise UrdfError(f"joint '{j.name}' is defined twice; joint names must be unique")
        joints[j.name] = j
    if not links:
        raise UrdfError(f"URDF robot '{root.get('name', '')}' has no <link>")
    return root.get("name"), links, joints


# ---------------------------------------------------------------------------
# Tree reduction
# ---------------------------------------------------------------------------


def _tree(links, joints):
    """(root link, parent joint of each link, child joints of each link)."""
    parent_joint: dict[str, _JointSpec] = {}
    children: dict[str, list[_JointSpec]] = {name: [] for name in links}
    for j in joints.values():
        for end in (j.parent, j.child):
            if end not in links:
                raise UrdfError(f"joint '{j.name}' refers to link '{end}', which is not defined")
        if j.child in parent_joint:
            raise UrdfError(
                f"link '{j.child}' is the child of joints '{parent_joint[j.child].name}' and "
                f"'{j.name}'; a URDF must be a tree (one parent joint per link)"
            )
        parent_joint[j.child] = j
        children[j.parent].append(j)
    roots = [name for name in links if name not in parent_joint]
    if len(roots) != 1:
        if not roots:
            raise UrdfError("the URDF joints form a cycle: every link is some joint's child")
        raise UrdfError(
            f"the URDF has {len(roots)} root links ({', '.join(repr(r) for r in roots)}); "
            "exactly one link may be no joint's child"
        )
    root = roots[0]
    # every link reachable from the root (no cycles, no detached parts)
    seen = {root}
    stack = [root]
    while stack:
        for j in children[stack.pop()]:
            if j.child not in seen:
                seen.add(j.child)
                stack.append(j.child)
    if len(seen) != len(links):
        lost = sorted(set(links) - seen)
        raise UrdfError(
            f"link '{lost[0]}' is not connected to the root link '{root}' (the joints form a cycle)"
        )
    return root, parent_joint, children


def _has_moving(link: str, children) -> bool:
    """Whether the subtree below ``link`` holds a joint that is not fixed."""
    stack = [link]
    while stack:
        for j in children[stack.pop()]:
            if j.type != "fixed":
                return True
            stack.append(j.child)
    return False


def _default_path(root: str, children) -> list[_JointSpec]:
    """Follow the non-branching moving joints from the root; end after the last one."""
    path: list[_JointSpec] = []
    last_moving = 0
    link = root
    while True:
        live = [
            j for j in children[link] if j.type != "fixed" or _has_moving(j.child, children)
        ]
        if not live:
            return path[:last_moving]
        if len(live) > 1:
            names = ", ".join(f"'{j.name}'" for j in live)
            raise UrdfError(
                f"link '{link}' branches into joints {names} that lead to moving joints; "
                "pass tip_link= to choose the arm's last link"
            )
        j = live[0]
        path.append(j)
        if j.type != "fixed":
            last_moving = len(path)
        link = j.child


def _path_to(tip: str, root: str, links, parent_joint) -> list[_JointSpec]:
    if tip not in links:
        raise UrdfError(
            f"tip_link '{tip}' is not a link of this URDF; links are {', '.join(sorted(links))}"
        )
    path = []
    link = tip
    while link != root:
        j = parent_joint[link]
        path.append(j)
        link = j.parent
    path.reverse()
    return path


def _weld(start: str, stop: _JointSpec | None, links, children, body: _Body | None):
    """Add every link welded to ``start`` (not through ``stop``) to ``body``.

    Returns the placement of ``stop``'s joint frame in the frame of ``start``
    (None when ``stop`` is None).
    """
    found = None
    stack = [(start, _Frame.identity())]
    while stack:
        name, frame = stack.pop()
        if body is not None:
            mass, com, inertia = links[name]
            body.add(mass, com, inertia, frame)
        for j in children[name]:
            placement = frame.compose(j.origin)
            if j is stop:
                found = placement
                continue
            # any other joint is locked at 0: its child frame is the joint frame
            stack.append((j.child, placement))
    return found


def _limits(j: _JointSpec):
    """(effort, velocity, (lower, upper) or None) of a moving joint of the arm, checked.

    A missing ``effort`` or ``velocity`` means no limit (inf); a given one must be in
    (0, MAX_NUMBER].  ``lower`` and ``upper`` may be infinite, but not in the wrong order.
    """
    what = f"joint '{j.name}' <limit"
    for key in ("effort", "velocity"):
        v = j.limit.get(key)
        if v is not None and not 0.0 < v <= MAX_NUMBER:
            raise UrdfError(
                f"{what} {key}>: must be a number in (0, {MAX_NUMBER:g}] (leave it out for no limit), got {v!r}"
            )
    effort = j.limit.get("effort", math.inf)
    velocity = j.limit.get("velocity", math.inf)
    if j.type == "revolute" and "lower" in j.limit and "upper" in j.limit:
        pos = (float(j.limit["lower"]), float(j.limit["upper"]))
        if not pos[0] <= pos[1]:
            raise UrdfError(f"{what} lower upper>: lower must be <= upper, got {pos[0]!r} > {pos[1]!r}")
    else:
        pos = None
    return float(effort), float(velocity), pos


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
