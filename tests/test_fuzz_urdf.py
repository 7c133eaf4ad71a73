"""Property-based tests of URDF import (dftc.robot.urdf.load_urdf), directly and through scenarios.

Every mutation of a shipped URDF (attribute values replaced by garbage, elements removed or
duplicated, joint types changed, bytes inserted, truncation), every binary or non-UTF-8 file,
entity bomb and external entity gives a checked UrdfArm or a one-line UrdfError; a known-bad
input always gives the error, naming what is wrong. Through a scenario the same files give exit 0
or one `dftc: error: robot.urdf: ...` line, exit 2.
"""
from __future__ import annotations

import copy
import math
import os
import subprocess
import sys
import tempfile
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dftc.robot.urdf import MAX_BYTES, SHIPPED_URDFS, UrdfArm, UrdfError, load_urdf, shipped_urdf

from conftest import budget, check_outcome, run_cli, toml_text

TIPS = {"ur5": None, "panda": "panda_hand", "kinova": None}
TEXTS = {name: shipped_urdf(name).read_text(encoding="utf-8") for name in SHIPPED_URDFS}
ARM_JOINTS = {name: load_urdf(TEXTS[name], tip_link=TIPS[name]).joint_names for name in SHIPPED_URDFS}

GARBAGE = st.one_of(
    st.sampled_from(["", " ", "nan", "NaN", "inf", "-inf", "1e400", "-1e400", "-10", "0", "-0", "1e308",
                     "-1e308", "1e-320", "abc", "1 2", "1 2 3 4", "0 0 0", "0 0 1e300", "9" * 5000, "0x10",
                     "1_0", " 5 ", "\u0661\u0662", "1e13", "panda_link0", "world", "fixed", "prismatic"]),
    st.text(max_size=12),
    st.floats().map(repr),
)
JOINT_TYPES = st.sampled_from(["revolute", "continuous", "fixed", "prismatic", "floating", "planar", "",
                               "REVOLUTE", "screw"])


def one_line(exc: Exception) -> str:
    message = str(exc)
    assert message and "\n" not in message and "\r" not in message, repr(message)
    return message


def check_arm(arm: UrdfArm) -> None:
    """What a loaded arm promises: n >= 1, finite positive masses, inertias, limits > 0."""
    assert arm.n >= 1 and len(arm.joint_names) == arm.n
    for link in arm.chain.links:
        assert math.isfinite(link.mass) and link.mass > 0.0
        for a in (link.origin_xyz, link.origin_rpy, link.axis, link.com, link.inertia):
            assert np.all(np.isfinite(a))
        assert np.linalg.eigvalsh(link.inertia)[0] > 0.0
    for e in arm.effort_limits + arm.velocity_limits:
        assert e > 0.0 and not math.isnan(e)
    for e in arm.effort_limits + arm.velocity_limits:
        assert math.isinf(e) or e <= 1e12
    for pos in arm.position_limits:
        assert pos is None or pos[0] <= pos[1]


def load_or_refuse(text, tip):
    """load_urdf(text): a checked arm, or None after a one-line UrdfError."""
    try:
        arm = load_urdf(text, tip_link=tip)
    except UrdfError as exc:
        one_line(exc)
        return None
    check_arm(arm)
    return arm


class Mutated:
    """A mutated URDF text; its repr lists the mutations, not the text."""

    def __init__(self, name: str, text: str, ops: list):
        self.name, self.text, self.ops = name, text, ops

    def __repr__(self):
        return f"Mutated({self.name!r}, {self.ops!r})"


def _describe(el: ET.Element) -> str:
    return f"<{el.tag} {el.get('name', '')}>".replace(" >", ">")


@st.composite
def mutated_urdf(draw, names=SHIPPED_URDFS):
    """A shipped URDF after 1-3 structural mutations."""
    name = draw(st.sampled_from(names))
    root = ET.fromstring(TEXTS[name])
    ops = []
    for _ in range(draw(st.integers(1, 3))):
        elems = list(root.iter())
        el = draw(st.sampled_from(elems))
        parents = {c: p for p in root.iter() for c in p}
        op = draw(st.sampled_from(["attr", "attr", "attr", "remove", "duplicate", "type", "rename", "new_attr"]))
        if op == "attr" and el.attrib:
            key, value = draw(st.sampled_from(sorted(el.attrib))), draw(GARBAGE)
            el.set(key, value)
            ops.append(f"{_describe(el)} {key}={value!r}")
        elif op == "remove" and el in parents:
            parents[el].remove(el)
            ops.append(f"remove {_describe(el)}")
        elif op == "duplicate" and el in parents:
            parents[el].append(copy.deepcopy(el))
            ops.append(f"duplicate {_describe(el)}")
        elif op == "type":
            joint, kind = draw(st.sampled_from(root.findall("joint"))), draw(JOINT_TYPES)
            joint.set("type", kind)
            ops.append(f"{_describe(joint)} type={kind!r}")
        elif op == "rename":
            links = root.findall("link") + root.findall("joint")
            a, b = draw(st.sampled_from(links)), draw(st.sampled_from(links))
            ops.append(f"{_describe(a)} name={b.get('name', '')!r}")
            a.set("name", b.get("name", ""))
        else:
            key, value = draw(st.sampled_from(["effort", "xyz", "value", "link", "unknown"])), draw(GARBAGE)
            el.set(key, value)
            ops.append(f"{_describe(el)} {key}={value!r}")
    return Mutated(name, ET.tostring(root, encoding="unicode"), ops)


@settings(max_examples=budget(3))
@given(case=mutated_urdf())
def test_mutated_urdf_loads_checked_or_refuses_in_one_line(case):
    load_or_refuse(case.text, TIPS[case.name])


BAD_EFFORT = st.sampled_from(["-10", "0", "-0", "-1e-9", "nan", "inf", "-inf", "1e400", "abc", "", "1e13"])


@settings(max_examples=budget(2))
@given(name=st.sampled_from(SHIPPED_URDFS), data=st.data())
def test_effort_limit_not_a_finite_positive_number_is_refused_naming_the_joint(name, data):
    joint = data.draw(st.sampled_from(ARM_JOINTS[name]))
    value = data.draw(BAD_EFFORT)
    key = data.draw(st.sampled_from(["effort", "velocity"]))
    root = ET.fromstring(TEXTS[name])
    el = next(j for j in root.findall("joint") if j.get("name") == joint)
    el.find("limit").set(key, value)
    with pytest.raises(UrdfError) as info:
        load_urdf(ET.tostring(root, encoding="unicode"), tip_link=TIPS[name])
    message = one_line(info.value)
    assert f"joint '{joint}'" in message and key in message, message


@settings(max_examples=budget(1))
@given(name=st.sampled_from(SHIPPED_URDFS), data=st.data())
def test_a_positive_effort_limit_is_the_arms_torque_limit(name, data):
    joint = data.draw(st.sampled_from(ARM_JOINTS[name]))
    value = data.draw(st.floats(1e-6, 1e12))
    root = ET.fromstring(TEXTS[name])
    next(j for j in root.findall("joint") if j.get("name") == joint).find("limit").set("effort", repr(value))
    arm = load_urdf(ET.tostring(root, encoding="unicode"), tip_link=TIPS[name])
    k = arm.joint_names.index(joint)
    assert arm.effort_limits[k] == value
    reference = load_urdf(TEXTS[name], tip_link=TIPS[name]).effort_limits
    assert arm.effort_limits[:k] + arm.effort_limits[k + 1:] == reference[:k] + reference[k + 1:]


DAMAGE = st.one_of(
    st.tuples(st.just("truncate"), st.floats(0.0, 1.0), st.just(b"")),
    st.tuples(st.just("insert"), st.floats(0.0, 1.0), st.binary(min_size=1, max_size=16)),
    st.tuples(st.just("non_utf8"), st.floats(0.0, 1.0),
              st.sampled_from([b"\xff", b"\xfe\xff", b"\xc3", b"\xe9t\xe9", b"\x80"])),
    st.tuples(st.just("nul"), st.floats(0.0, 1.0), st.just(b"\x00")),
    st.tuples(st.sampled_from(["utf-16", "utf-16-le", "utf-16-be", "utf-32"]), st.just(0.0), st.just(b"")),
    st.tuples(st.just("binary"), st.just(0.0), st.binary(max_size=2000)),
)


def damaged(name: str, damage) -> tuple[bytes, bool]:
    """(file bytes, known to be invalid) of a shipped URDF after byte-level damage."""
    op, where, piece = damage
    data = TEXTS[name].encode("utf-8")
    at = round(where * len(data))
    if op == "truncate":
        return data[:at], at < data.rindex(b"</robot>") + len(b"</robot>")
    if op in ("insert", "non_utf8", "nul"):
        return data[:at] + piece + data[at:], op != "insert"
    if op == "binary":
        return piece, True
    return TEXTS[name].encode(op), True


@settings(max_examples=budget(3))
@given(name=st.sampled_from(SHIPPED_URDFS), damage=DAMAGE)
def test_damaged_or_binary_file_gives_a_one_line_error(name, damage, tmp_path_factory):
    data, bad = damaged(name, damage)
    path = Path(tempfile.mkdtemp(dir=tmp_path_factory.getbasetemp())) / f"{name}.urdf"
    path.write_bytes(data)
    try:
        arm = load_urdf(path, tip_link=TIPS[name])
    except UrdfError as exc:
        one_line(exc)
        return
    assert not bad, f"a damaged file was accepted: {data[:80]!r}"
    check_arm(arm)


def billion_laughs(levels: int, width: int) -> str:
    ents = ['<!ENTITY lol0 "lol">'] + [
        f'<!ENTITY lol{i} "{("&lol%d;" % (i - 1)) * width}">' for i in range(1, levels + 1)]
    return (f'<?xml version="1.0"?>\n<!DOCTYPE robot [{"".join(ents)}]>\n'
            f'<robot name="&lol{levels};"><link name="a"/></robot>')


def quadratic_blowup(size: int, refs: int) -> str:
    return (f'<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY a "{"x" * size}">]>'
            f'<robot name="r"><link name="{"&a;" * refs}"/></robot>')


EXTERNAL = [
    '<!DOCTYPE robot [<!ENTITY x SYSTEM "file:///etc/passwd">]><robot name="&x;"><link name="a"/></robot>',
    '<!DOCTYPE robot [<!ENTITY x SYSTEM "http://127.0.0.1:9/x">]><robot name="r"><link name="&x;"/></robot>',
    '<!DOCTYPE robot [<!ENTITY % p SYSTEM "file:///etc/passwd"> %p;]><robot name="r"/>',
    '<!DOCTYPE robot SYSTEM "http://127.0.0.1:9/robot.dtd"><robot name="r"/>',
    '<!DOCTYPE robot PUBLIC "-//x//y" "file:///etc/passwd"><robot name="r"/>',
    '<?xml version="1.0"?><!DOCTYPE robot><robot name="r"/>',
]


@settings(max_examples=budget(1))
@given(text=st.one_of(st.builds(billion_laughs, st.integers(1, 12), st.integers(2, 12)),
                      st.builds(quadratic_blowup, st.sampled_from([10, 10_000, 100_000]),
                                st.sampled_from([1, 1000, 10_000])),
                      st.sampled_from(EXTERNAL)))
def test_entities_are_refused_never_expanded_or_fetched(text):
    with pytest.raises(UrdfError) as info:
        load_urdf(text)
    assert "DOCTYPE" in one_line(info.value)


def test_entity_declaration_inside_a_shipped_arm_is_refused(tmp_path):
    text = TEXTS["ur5"].replace('<robot name="ur5"', '<!DOCTYPE robot [<!ENTITY m "3.7">]>\n<robot name="ur5"', 1)
    path = tmp_path / "ur5.urdf"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(UrdfError, match="DOCTYPE"):
        load_urdf(path)


def test_not_a_regular_file_or_too_large_is_refused_before_reading(tmp_path):
    with pytest.raises(UrdfError, match="not a regular file"):
        load_urdf(tmp_path)
    big = tmp_path / "big.urdf"
    with open(big, "wb") as fh:          # sparse: nothing is written but the size
        fh.truncate(MAX_BYTES + 1)
    with pytest.raises(UrdfError, match=f"at most {MAX_BYTES}"):
        load_urdf(big)
    with pytest.raises(UrdfError, match="at most"):
        load_urdf("<robot>" + " " * MAX_BYTES + "</robot>")
    with pytest.raises(UrdfError, match="cannot read"):
        load_urdf(str(tmp_path / "a\x00b.urdf"))


def test_fifo_and_device_are_refused_without_blocking(tmp_path):
    fifo = tmp_path / "arm.urdf"
    os.mkfifo(fifo)
    code = ("import sys; from dftc.robot.urdf import load_urdf, UrdfError\n"
            "try:\n    load_urdf(sys.argv[1])\nexcept UrdfError as exc:\n    print(exc); sys.exit(3)\n")
    for path in (fifo, "/dev/zero"):
        res = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=120)
        assert res.returncode == 3, res.stderr
        assert "not a regular file" in res.stdout and res.stdout.count("\n") == 1, res.stdout


# ----------------------------------------------------------------------------- through a scenario

UR5_SCENARIO = tomllib.loads((Path(shipped_urdf("ur5")).parent.parent / "scenarios" / "ur5_arm.toml")
                             .read_text(encoding="utf-8"))


@settings(max_examples=budget(1))
@given(case=st.one_of(mutated_urdf(names=("ur5",)), BAD_EFFORT.map(lambda v: Mutated(
    "ur5", TEXTS["ur5"].replace('effort="150.0"', f'effort="{v}"', 1), [f"first effort={v!r}"]))))
def test_scenario_with_a_damaged_urdf_validates_or_refuses_naming_robot_urdf(case, tmp_path_factory):
    text = case.text
    folder = Path(tempfile.mkdtemp(dir=tmp_path_factory.getbasetemp()))
    (folder / "arm.urdf").write_text(text, encoding="utf-8")
    raw = copy.deepcopy(UR5_SCENARIO)
    raw["robot"]["urdf"] = "arm.urdf"        # relative to the scenario file
    scenario = folder / "arm.toml"
    scenario.write_text(toml_text(raw), encoding="utf-8")
    try:
        load_urdf(text)
        bad = False
    except UrdfError:
        bad = True
    res = run_cli(["validate", scenario])
    check_outcome(res, command="validate", must_refuse=bad, field="robot.urdf" if bad else None, files=[scenario])
