"""Reading and checking a URDF's XML: its links' inertials and its joints' elements and limits.

Nothing is evaluated and nothing is fetched.  Every problem raises
:class:`UrdfError` (a :class:`ValueError`) with a one-line message naming the
element: a file that is not a regular file, is larger than :data:`MAX_BYTES`
or is not UTF-8 text; malformed XML; a ``<!DOCTYPE>`` (entity declarations are
refused, never expanded or fetched); a number that is not finite or exceeds
its bound (:data:`MAX_LENGTH` m, :data:`MAX_MASS` kg, :data:`MAX_INERTIA`
kg m^2, :data:`MAX_ANGLE` rad, :data:`MAX_NUMBER`); on a moving joint of the
arm (:func:`_limits`), an ``effort`` or ``velocity`` limit that is not a
finite number > 0 (a missing one means no limit) or ``lower > upper``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from xml.parsers import expat
from pathlib import Path

import numpy as np

from dftc.io.schema import ANGLE, INERTIA, LENGTH, MASS, MAX_MAGNITUDE
from dftc.io.textio import one_line, read_text, show
from .rigid import Frame as _Frame

#: Largest URDF accepted, in bytes (as a file or as text), checked before reading;
#: the shipped arms are 10-15 kB.
MAX_BYTES = 1 << 20

# Bounds on the numbers of a URDF, those of a scenario (io/schema.py), so that no product of them
# overflows while the links are combined: lengths [m], masses [kg], inertias [kg m^2], angles
# [rad], and every other number (axis components, limits).
MAX_LENGTH, MAX_MASS, MAX_INERTIA, MAX_ANGLE, MAX_NUMBER = LENGTH, MASS, INERTIA, ANGLE, MAX_MAGNITUDE

MOVING_TYPES = ("revolute", "continuous")
LOCKABLE_TYPES = ("fixed", "revolute", "continuous", "prismatic", "floating", "planar")


class UrdfError(ValueError):
    """A URDF that cannot be read as a serial arm of revolute joints (a one-line message)."""

    def __init__(self, message: str):
        super().__init__(one_line(message))   # names and values come from the file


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
