"""The tree of a parsed URDF: its root, the arm's path of joints, and the links welded to each body.

The rules are those of :mod:`dftc.robot.urdf`: the root is the one link that is
no joint's child; the arm is the path from the root to ``tip_link`` (or, without
one, along the moving joints for as long as they do not branch); every joint off
the path is locked at 0 and the links it carries are welded to the body they
hang from.
"""

from __future__ import annotations

from .rigid import CompositeBody as _Body
from .rigid import Frame as _Frame
from .urdf_parse import UrdfError, _JointSpec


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
