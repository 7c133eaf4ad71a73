"""URDF import against Pinocchio's own URDF parser, and its error messages."""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from dftc.robot.chain import (  # noqa: E402
    forward_dynamics,
    mass_matrix,
    rnea,
    to_pinocchio,
    workspace_size,
)
from dftc.robot.urdf import (  # noqa: E402
    SHIPPED_URDFS,
    UrdfArm,
    UrdfError,
    load_shipped,
    load_urdf,
    shipped_urdf,
)

N_STATES = 20
RTOL = 1e-9
FLOOR = 1e-12


def relerr(value, ref) -> float:
    value = np.asarray(value)
    ref = np.asarray(ref)
    return float(np.linalg.norm(value - ref) / max(np.linalg.norm(ref), FLOOR))


def pinocchio_arm_model(urdf_path, arm: UrdfArm):
    """Pinocchio's import of the same file, the joints outside the arm locked at 0."""
    model = pin.buildModelFromUrdf(str(urdf_path))
    lock = [j for j in range(1, model.njoints) if model.names[j] not in arm.joint_names]
    if lock:
        model = pin.buildReducedModel(model, lock, pin.neutral(model))
    model.gravity = pin.Motion(np.asarray(arm.chain.gravity, dtype=np.float64).copy(), np.zeros(3))
    return model


def pin_configuration(model, arm: UrdfArm, q: np.ndarray) -> np.ndarray:
    """Pinocchio's q for joint angles q: continuous joints are (cos, sin) pairs (nq = 2)."""
    qp = np.empty(model.nq)
    for k, name in enumerate(arm.joint_names):
        joint = model.joints[model.getJointId(name)]
        assert joint.idx_v == k and joint.nv == 1
        if joint.nq == 2:
            qp[joint.idx_q : joint.idx_q + 2] = (math.cos(q[k]), math.sin(q[k]))
        else:
            assert joint.nq == 1
            qp[joint.idx_q] = q[k]
    return qp


def worst_errors(arm: UrdfArm, model, seed: int) -> dict[str, float]:
    """Largest relative error of CRBA, RNEA (with gravity) and ABA over random states."""
    A = arm.chain.arrays()
    n = arm.n
    assert model.nv == n
    data = model.createData()
    own = to_pinocchio(arm.chain)
    own_data = own.createData()
    work = np.zeros(workspace_size(n))
    M = np.empty((n, n))
    tau = np.empty(n)
    ddq_out = np.empty(n)
    worst = {"crba": 0.0, "rnea": 0.0, "aba": 0.0, "to_pinocchio": 0.0}
    rng = np.random.default_rng(seed)
    for _ in range(N_STATES):
        q = rng.uniform(-np.pi, np.pi, size=n)
        dq = rng.normal(scale=2.0, size=n)
        ddq = rng.normal(scale=5.0, size=n)
        u = rng.normal(scale=10.0, size=n)
        qp = pin_configuration(model, arm, q)

        mass_matrix(A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, A.armature, q, M, work)
        Mp = np.triu(pin.crba(model, data, qp))
        Mp = Mp + np.triu(Mp, 1).T
        worst["crba"] = max(worst["crba"], relerr(M, Mp))

        rnea(A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, A.gravity, A.armature, q, dq, ddq, tau, work)
        worst["rnea"] = max(worst["rnea"], relerr(tau, pin.rnea(model, data, qp, dq, ddq)))

        forward_dynamics(
            A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, A.gravity, A.armature, q, dq, u, ddq_out, work
        )
        worst["aba"] = max(worst["aba"], relerr(ddq_out, pin.aba(model, data, qp, dq, u)))

        # the chain's own Pinocchio export is the same model
        tau_own = pin.rnea(own, own_data, q, dq, ddq)
        worst["to_pinocchio"] = max(
            worst["to_pinocchio"], relerr(tau_own, pin.rnea(model, data, qp, dq, ddq))
        )
    return worst


# ---------------------------------------------------------------------------
# Shipped robots
# ---------------------------------------------------------------------------

SHIPPED_DOF = {"ur5": 6, "panda": 7, "kinova": 6}


def test_shipped_names():
    assert set(SHIPPED_URDFS) == set(SHIPPED_DOF)
    for name in SHIPPED_URDFS:
        path = shipped_urdf(name)
        assert path.is_file()
        text = path.read_text()
        assert "example-robot-data 6.0.0" in text and "License" in text
        tags = {el.tag for el in ET.fromstring(text).iter()}
        assert not tags & {"visual", "collision", "mesh"}
    with pytest.raises(UrdfError, match="'nope'"):
        shipped_urdf("nope")


@pytest.mark.parametrize("name", sorted(SHIPPED_URDFS))
def test_shipped_against_pinocchio(name):
    arm = load_shipped(name)
    assert arm.n == SHIPPED_DOF[name]
    assert arm.source == str(shipped_urdf(name))
    assert len(arm.joint_names) == len(arm.effort_limits) == len(arm.velocity_limits) == arm.n
    assert all(e > 0 and math.isfinite(e) for e in arm.effort_limits)
    model = pinocchio_arm_model(shipped_urdf(name), arm)
    assert tuple(model.names[1:]) == arm.joint_names
    worst = worst_errors(arm, model, seed=sum(map(ord, name)))
    assert max(worst.values()) <= RTOL, worst


def test_shipped_gravity_is_the_callers():
    g = (0.5, -2.0, -9.0)
    arm = load_shipped("ur5", gravity=g)
    assert np.array_equal(arm.chain.gravity, g)
    model = pinocchio_arm_model(shipped_urdf("ur5"), arm)
    assert max(worst_errors(arm, model, seed=5).values()) <= RTOL


def test_ur5_limits_and_names():
    arm = load_shipped("ur5")
    assert arm.joint_names[0] == "shoulder_pan_joint" and arm.joint_names[-1] == "wrist_3_joint"
    assert arm.effort_limits == (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
    assert arm.velocity_limits == (3.15, 3.15, 3.15, 3.2, 3.2, 3.2)
    assert arm.position_limits[2] == (-3.14159265359, 3.14159265359)
    assert arm.chain.name == "ur5"
    # the base link (4 kg) is not part of the arm; the links' masses are
    assert math.isclose(float(sum(lk.mass for lk in arm.chain.links)), 3.7 + 8.393 + 2.275 + 2 * 1.219 + 0.1879)


def test_kinova_continuous_joints_have_no_position_limits():
    arm = load_shipped("kinova")
    assert [p is None for p in arm.position_limits] == [True, False, False, True, False, True]


def test_panda_fingers_need_a_tip_and_weld_after_it():
    with pytest.raises(UrdfError, match="panda_hand.*tip_link"):
        load_urdf(shipped_urdf("panda"))
    hand = load_shipped("panda")
    # every tip after joint 7 gives the same last body (hand and fingers welded on)
    for tip in ("panda_link7", "panda_link8", "panda_hand_tcp", "panda_leftfinger"):
        if tip == "panda_leftfinger":
            with pytest.raises(UrdfError, match="panda_finger_joint1.*prismatic"):
                load_urdf(shipped_urdf("panda"), tip_link=tip)
            continue
        other = load_urdf(shipped_urdf("panda"), tip_link=tip)
        for a, b in zip(hand.chain.arrays(), other.chain.arrays()):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-15)
    last = hand.chain.links[-1]
    assert math.isclose(last.mass, 0.735522 + 0.73 + 2 * 0.015)


# ---------------------------------------------------------------------------
# A synthetic URDF with every reduction rule
# ---------------------------------------------------------------------------


def inertial(mass, xyz="0 0 0", rpy="0 0 0", ixx=0.02, iyy=0.03, izz=0.04, ixy=0.001, ixz=-0.002, iyz=0.003):
    return (
        f'<inertial><origin xyz="{xyz}" rpy="{rpy}"/><mass value="{mass}"/>'
        f'<inertia ixx="{ixx}" ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" izz="{izz}"/></inertial>'
    )


def joint(name, type_, parent, child, xyz="0 0 0", rpy="0 0 0", axis=None, limit=None):
    axis_el = f'<axis xyz="{axis}"/>' if axis else ""
    limit_el = f"<limit {limit}/>" if limit else ""
    return (
        f'<joint name="{name}" type="{type_}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="{rpy}"/>{axis_el}{limit_el}</joint>'
    )


def synthetic_urdf(**override) -> str:
    """World, two fixed base links, 4 moving joints (one continuous, unaligned axes),
    a heavy rotated sensor on a fixed joint mid-chain, a locked revolute side branch,
    a massless link that gets its mass from a welded hand, and a prismatic finger."""
    parts = {
        # base: fixed links before the first moving joint
        "world": '<link name="world"/>',
        "pedestal": f'<link name="pedestal">{inertial(20.0, "0 0 0.3")}</link>',
        "mount": f'<link name="mount">{inertial(1.0, "0.01 0 0")}</link>',
        "base_cam": f'<link name="base_cam">{inertial(0.4)}</link>',
        "j_world": joint("world_to_pedestal", "fixed", "world", "pedestal", "0.1 -0.2 0.05"),
        "j_mount": joint("pedestal_to_mount", "fixed", "pedestal", "mount", "0 0 0.6", "0.2 -0.1 0.3"),
        "j_base_cam": joint("base_cam_joint", "fixed", "pedestal", "base_cam", "0.2 0 0.5"),
        # the arm
        "link1": f'<link name="link1">{inertial(3.0, "0.02 0.01 0.15", "0.3 0.2 0.1")}</link>',
        "j1": joint("j1", "revolute", "mount", "link1", "0 0 0.1", "0 0 0.4", "0 0 1",
                    'lower="-2.5" upper="2.5" effort="80" velocity="2.0"'),
        "link2": f'<link name="link2">{inertial(2.5, "0.2 0 0", "-0.4 0.1 0.9", ixx=0.01, iyy=0.08, izz=0.085)}</link>',
        "j2": joint("j2", "continuous", "link1", "link2", "0 0.05 0.3", "1.2 -0.3 0.2", "0.3 -0.5 0.8"),
        # heavy sensor, offset and rotated, on a fixed joint between j2 and j3
        "sensor": f'<link name="sensor">{inertial(4.0, "0.03 -0.02 0.05", "0.5 1.1 -0.7", ixx=0.05, iyy=0.06, izz=0.07)}</link>',
        "j_sensor": joint("sensor_mount", "fixed", "link2", "sensor", "0.4 0.02 -0.01", "0.1 1.5707963267948966 0.3"),
        # locked revolute side branch hanging from link2 (off the path)
        "cable": f'<link name="cable">{inertial(0.7, "0 0.1 0")}</link>',
        "j_cable": joint("cable_joint", "revolute", "link2", "cable", "0.1 0.1 0", "0.2 0 0", "1 0 0",
                         'lower="-1" upper="1" effort="1" velocity="1"'),
        # j3 is placed on the sensor link (so its origin composes through the fixed joint)
        "link3": f'<link name="link3">{inertial(1.5, "0 0 0.1", "0 0.3 0", ixx=0.02, iyy=0.02, izz=0.01, ixy=0, ixz=0, iyz=0)}</link>',
        "j3": joint("j3", "revolute", "sensor", "link3", "0.05 0 0.1", "0 0 0", "0 1 0",
                    'lower="-1.5" upper="1.5" effort="40" velocity="2.5"'),
        # link4 has no <inertial>; the welded hand and finger give it its mass
        "link4": '<link name="link4"/>',
        "j4": joint("j4", "revolute", "link3", "link4", "0 0 0.25", "0 0 0", "1 0 0",
                    'lower="-3" upper="3" effort="15" velocity="4"'),
        "hand": f'<link name="hand">{inertial(0.9, "0 0 0.04", "0.1 0.2 0.3", ixx=0.003, iyy=0.004, izz=0.002, ixy=0, ixz=0, iyz=0)}</link>',
        "j_hand": joint("hand_joint", "fixed", "link4", "hand", "0 0 0.05", "0 0 -0.785"),
        "finger": f'<link name="finger">{inertial(0.2, "0 0.01 0.02", ixx=1e-4, iyy=1e-4, izz=5e-5, ixy=0, ixz=0, iyz=0)}</link>',
        "j_finger": joint("finger_joint", "prismatic", "hand", "finger", "0 0.02 0.06", "0 0 0", "0 1 0",
                          'lower="0" upper="0.04" effort="20" velocity="0.2"'),
        "tool": '<link name="tool"/>',
        "j_tool": joint("tool_joint", "fixed", "hand", "tool", "0 0 0.1"),
    }
    parts.update(override)
    body = "\n  ".join(v for v in parts.values() if v)
    return f'<?xml version="1.0"?>\n<robot name="synthetic">\n  {body}\n</robot>\n'


def test_rotation_to_rpy_round_trip():
    from dftc.robot.chain import rpy_to_matrix
    from dftc.robot.rigid import matrix_to_rpy as _matrix_to_rpy

    rng = np.random.default_rng(3)
    cases = [rng.uniform(-np.pi, np.pi, size=3) for _ in range(200)]
    for pitch in (np.pi / 2, -np.pi / 2, 1.57079632679, np.pi / 2 - 1e-9, -np.pi / 2 + 1e-13):
        cases += [np.array([r, pitch, y]) for r, y in rng.uniform(-np.pi, np.pi, size=(5, 2))]
    for rpy in cases:
        # a product (as composed placements are): its tiny entries near gimbal
        # lock carry rounding errors, which the naive roll/yaw formulas amplify
        Ra = rpy_to_matrix(rng.uniform(-np.pi, np.pi, size=3))
        R = Ra @ (Ra.T @ rpy_to_matrix(rpy))
        assert np.max(np.abs(rpy_to_matrix(_matrix_to_rpy(R)) - R)) <= 1e-14


def test_synthetic_against_pinocchio(tmp_path):
    text = synthetic_urdf()
    path = tmp_path / "synthetic.urdf"
    path.write_text(text)
    for tip in ("link4", "hand", "tool"):
        arm = load_urdf(text, tip_link=tip, gravity=(0.3, -0.4, -9.7))
        assert arm.joint_names == ("j1", "j2", "j3", "j4")
        assert arm.source == "<string>"
        assert arm.chain.name == "synthetic"
        model = pinocchio_arm_model(path, arm)
        assert model.nq == 5 and model.nv == 4  # j2 is continuous: (cos, sin)
        worst = worst_errors(arm, model, seed=17)
        assert max(worst.values()) <= RTOL, (tip, worst)
    # the welded masses: sensor and cable on link 2, hand and finger on link 4
    masses = [lk.mass for lk in arm.chain.links]
    np.testing.assert_allclose(masses, [3.0, 2.5 + 4.0 + 0.7, 1.5, 0.9 + 0.2], rtol=1e-15)
    assert arm.effort_limits == (80.0, math.inf, 40.0, 15.0)
    assert arm.velocity_limits == (2.0, math.inf, 2.5, 4.0)
    assert arm.position_limits == ((-2.5, 2.5), None, (-1.5, 1.5), (-3.0, 3.0))
    from_path = load_urdf(path, tip_link="tool")
    assert from_path.source == str(path)
    for a, b in zip(from_path.chain.arrays(), load_urdf(str(path), tip_link="tool").chain.arrays()):
        assert np.array_equal(a, b)


def test_synthetic_default_tip_without_branches():
    # without the side branch and the finger, the moving joints form a chain
    text = synthetic_urdf(cable="", j_cable="", finger="", j_finger="")
    arm = load_urdf(text)
    assert arm.joint_names == ("j1", "j2", "j3", "j4")
    ref = load_urdf(synthetic_urdf(), tip_link="tool")
    # same chain except the cable and finger masses
    assert math.isclose(arm.chain.links[1].mass + 0.7, ref.chain.links[1].mass)
    assert math.isclose(arm.chain.links[3].mass + 0.2, ref.chain.links[3].mass)


def test_min_inertia_and_min_mass():
    # a point mass moving link: singular inertia, accepted with min_inertia
    point = '<link name="link3"><inertial><mass value="1.5"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>'
    text = synthetic_urdf(link3=point)
    with pytest.raises(UrdfError, match="link 'link3'.*not positive definite"):
        load_urdf(text, tip_link="hand")
    arm = load_urdf(text, tip_link="hand", min_inertia=1e-6)
    np.testing.assert_allclose(arm.chain.links[2].inertia, 1e-6 * np.eye(3), rtol=0, atol=1e-18)
    # a massless moving link, accepted with min_mass and min_inertia
    text = synthetic_urdf(link3='<link name="link3"/>')
    with pytest.raises(UrdfError, match="link 'link3'.*zero mass"):
        load_urdf(text, tip_link="hand")
    arm = load_urdf(text, tip_link="hand", min_mass=1e-3, min_inertia=1e-6)
    assert arm.chain.links[2].mass == 1e-3


# ---------------------------------------------------------------------------
# Errors
# ---------------------------------------------------------------------------


def _error(text, **kwargs) -> str:
    with pytest.raises(UrdfError) as info:
        load_urdf(text, **kwargs)
    msg = str(info.value)
    assert "\n" not in msg and isinstance(info.value, ValueError)
    return msg


def test_prismatic_on_path():
    msg = _error(synthetic_urdf(), tip_link="finger")
    assert "finger_joint" in msg and "prismatic" in msg and "revolute, continuous and fixed" in msg
    text = synthetic_urdf(j3=joint("j3", "floating", "sensor", "link3"))
    msg = _error(text, tip_link="hand")
    assert "'j3'" in msg and "floating" in msg


def test_branching_without_tip():
    msg = _error(synthetic_urdf())
    assert "'link2'" in msg and "tip_link" in msg and "cable_joint" in msg


def test_unknown_tip():
    msg = _error(synthetic_urdf(), tip_link="gripper_tcp")
    assert "'gripper_tcp'" in msg


def test_massless_moving_link():
    text = synthetic_urdf(link3='<link name="link3"/>')
    msg = _error(text, tip_link="hand")
    assert "'link3'" in msg and "'j3'" in msg and "zero mass" in msg and "min_mass" in msg


def test_triangle_inequality():
    bad = f'<link name="link1">{inertial(3.0, ixx=0.01, iyy=0.01, izz=0.05, ixy=0, ixz=0, iyz=0)}</link>'
    msg = _error(synthetic_urdf(link1=bad), tip_link="hand")
    assert "'link1'" in msg and "triangle inequality" in msg


def test_malformed_xml():
    text = synthetic_urdf().replace("</robot>", "")
    msg = _error(text)
    assert "malformed URDF XML" in msg and "line" in msg
    msg = _error('<robot name="r"><link name="a"><inertial></link></robot>')
    assert "malformed" in msg and '<link name="a">' in msg


@pytest.mark.parametrize(
    "override, tip, needle",
    [
        ({"j2": joint("j2", "ball", "link1", "link2")}, "hand", "'j2'.*'ball'"),
        ({"j2": joint("j2", "revolute", "link1", "link_x")}, "hand", "'j2'.*'link_x'"),
        ({"j2": joint("j2", "revolute", "link1", "link2", axis="0 0 0")}, "hand", "'j2'.*nonzero"),
        ({"j2": joint("j2", "revolute", "link1", "link2", axis="0 a 1")}, "hand", "'j2'.*axis"),
        ({"link1": '<link name="link1"><inertial><mass value="-1"/></inertial></link>'}, "hand", "'link1'.*mass"),
        ({"j_cable": joint("cable_joint", "revolute", "link2", "link3")}, "hand", "'link3'.*child of"),
        ({"extra": '<link name="stray"/>'}, "hand", "2 root links.*'stray'"),
        ({}, "pedestal", "no revolute or continuous joint.*'pedestal'"),
    ],
)
def test_other_errors(override, tip, needle):
    import re

    msg = _error(synthetic_urdf(**override), tip_link=tip)
    assert re.search(needle, msg), msg


def test_not_a_robot_and_missing_file(tmp_path):
    assert "<robot>" in _error("<model/>")
    assert "nothing.urdf" in _error(tmp_path / "nothing.urdf")


# ---------------------------------------------------------------------------
# Hostile files and values: refused in one line, never read past a limit or expanded
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("value", ["-10", "0", "-0", "nan", "inf", "-inf", "1e400", "1e13", "", "ten"])
@pytest.mark.parametrize("key", ["effort", "velocity"])
def test_limit_that_is_not_a_finite_positive_number_is_refused_naming_the_joint(key, value):
    limit = 'lower="-1.5" upper="1.5" effort="40" velocity="2.5"'.replace(
        f'{key}="{"40" if key == "effort" else "2.5"}"', f'{key}="{value}"')
    override = {"j3": joint("j3", "revolute", "sensor", "link3", "0.05 0 0.1", "0 0 0", "0 1 0", limit)}
    msg = _error(synthetic_urdf(**override), tip_link="hand")
    assert "joint 'j3'" in msg and key in msg, msg


def test_limit_of_a_joint_off_the_arm_is_not_the_arms_business():
    """The fixed base joint of the shipped Kinova has effort="0"; the locked cable joint may too."""
    assert load_shipped("kinova").n == 6
    override = {"j_cable": joint("cable_joint", "revolute", "link2", "cable", "0.1 0.1 0", "0.2 0 0", "1 0 0",
                                 'lower="-1" upper="1" effort="-5" velocity="0"')}
    assert load_urdf(synthetic_urdf(**override), tip_link="hand").n == 4


def test_lower_above_upper_is_refused():
    override = {"j1": joint("j1", "revolute", "mount", "link1", "0 0 0.1", "0 0 0.4", "0 0 1",
                            'lower="2.5" upper="-2.5" effort="80" velocity="2.0"')}
    msg = _error(synthetic_urdf(**override), tip_link="hand")
    assert "joint 'j1'" in msg and "lower" in msg


@pytest.mark.parametrize("override, needle", [
    ({"link1": f'<link name="link1">{inertial(2e6)}</link>'}, "'link1' <mass> value= must be finite, of magnitude <= 1e+06"),
    ({"link1": f'<link name="link1">{inertial(3.0, ixx=1e7)}</link>'}, "'link1' <inertia> ixx="),
    ({"link1": f'<link name="link1">{inertial(3.0, xyz="0 0 1e4")}</link>'}, "'link1' <inertial> <origin xyz>"),
    ({"j2": joint("j2", "continuous", "link1", "link2", "0 1e300 0", "0 0 0", "0 0 1")}, "'j2' <origin xyz>"),
    ({"j2": joint("j2", "continuous", "link1", "link2", "0 0 0", "0 0 1e308", "0 0 1")}, "'j2' <origin rpy>"),
    ({"j2": joint("j2", "continuous", "link1", "link2", axis="0 0 1e300")}, "'j2' <axis xyz>"),
])
def test_numbers_beyond_their_bounds_are_refused(override, needle):
    """Bounded inputs: no product of them overflows while the links are combined."""
    assert needle in _error(synthetic_urdf(**override), tip_link="hand")


def test_binary_and_non_utf8_files_are_refused_in_one_line(tmp_path):
    for name, data in {"latin1": synthetic_urdf().replace('"synthetic"', '"s\u00e9"').encode("latin-1"),
                       "binary": bytes(range(256)) * 4, "utf16": synthetic_urdf().encode("utf-16")}.items():
        path = tmp_path / f"{name}.urdf"
        path.write_bytes(data)
        assert "not UTF-8" in _error(path)
    path = tmp_path / "utf16le.urdf"                # no BOM: valid UTF-8 bytes, NUL characters
    path.write_bytes(synthetic_urdf().encode("utf-16-le"))
    assert "NUL" in _error(path)
    path = tmp_path / "bom.urdf"                    # a UTF-8 byte order mark is fine
    path.write_bytes(b"\xef\xbb\xbf" + synthetic_urdf().encode("utf-8"))
    assert load_urdf(path, tip_link="hand").n == 4


def test_nul_does_not_cut_the_document_short():
    text = synthetic_urdf().replace("</robot>", "\x00<link name='x'/></robot>")
    assert "NUL character" in _error(text)


def test_control_characters_from_the_file_stay_on_one_line():
    override = {"j2": joint("j2", "revolute", "link1", "link&#10;&#13;2")}
    msg = _error(synthetic_urdf(**override), tip_link="hand")
    assert "'link\\n\\r2'" in msg


def test_entities_are_refused_not_expanded():
    lol = '<!DOCTYPE robot [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]>'
    assert "DOCTYPE" in _error(synthetic_urdf().replace("<robot", lol + "<robot", 1))
    ext = '<!DOCTYPE robot [<!ENTITY x SYSTEM "file:///etc/hostname">]>'
    assert "DOCTYPE" in _error(synthetic_urdf().replace('<robot name="synthetic">', ext + '<robot name="&x;">'))


def test_special_and_oversized_files_are_refused_before_reading(tmp_path):
    from dftc.robot.urdf import MAX_BYTES

    assert "not a regular file" in _error(tmp_path)
    fifo = tmp_path / "arm.urdf"
    os.mkfifo(fifo)                                 # opening it would block: refused on its stat
    assert "not a regular file" in _error(fifo)
    assert "not a regular file" in _error("/dev/zero")
    big = tmp_path / "big.urdf"
    with open(big, "wb") as fh:
        fh.truncate(MAX_BYTES + 1)
    assert f"{MAX_BYTES + 1} bytes (allowed: at most {MAX_BYTES})" in _error(big)


def test_negative_effort_through_a_scenario_is_refused(tmp_path, capsys):
    """effort="-10" used to pin every command at -10 N m and exit 0."""
    from dftc import cli

    text = shipped_urdf("ur5").read_text(encoding="utf-8").replace('effort="150.0"', 'effort="-10"', 1)
    (tmp_path / "arm.urdf").write_text(text, encoding="utf-8")
    scenario = (shipped_urdf("ur5").parent.parent / "scenarios" / "ur5_arm.toml").read_text(encoding="utf-8")
    path = tmp_path / "arm.toml"
    path.write_text(scenario.replace('urdf = "ur5"', 'urdf = "arm.urdf"'), encoding="utf-8")
    assert cli.main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("dftc: error: robot.urdf: ")
    assert "joint 'shoulder_pan_joint' <limit effort>" in err and "-10" in err
