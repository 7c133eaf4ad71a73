"""Arms from modules and URDF: dynamics against Pinocchio, assembly rules, module properties."""
import copy

import numpy as np
import pinocchio as pin
import pytest

from dftc.io import scenario
from dftc.engine import sim
from dftc.cli import main
from dftc.robot.chain import to_pinocchio
from dftc.robot.closed_form import config_a_chain
from dftc.robot.modules import AssemblyError, JointSpec, LinkSpec, assemble
from dftc.robot.plant import accelerations

from helpers import shortened, to_toml

CHAIN_SCENARIOS = [n for n in scenario.SHIPPED if n != "paper_config_a"]


def _relerr(a, b):
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-12))


@pytest.mark.parametrize("name", CHAIN_SCENARIOS)
def test_every_shipped_chain_matches_pinocchio(name):
    """The loop's own accelerations (friction zeroed) against Pinocchio's ABA, and the local split's
    M_i against CRBA's diagonal, for the arm exactly as the scenario builds it (armature included)."""
    b = sim.build(scenario.shipped(name))
    plant = b.plant
    n = plant.n
    model = to_pinocchio(plant.chain)
    data = model.createData()
    cf, chain = plant.compiled()
    work = plant.workspace()
    no_friction = np.zeros_like(plant.friction)
    ddq = np.zeros(n)
    rng = np.random.default_rng(7)
    for _ in range(20):
        q, dq, tau = rng.uniform(-2, 2, n), rng.uniform(-2, 2, n), rng.uniform(-20, 20, n)
        accelerations(cf, chain, work, no_friction, q, dq, tau, ddq)
        assert _relerr(ddq, pin.aba(model, data, q, dq, tau)) <= 1e-9
    M0 = pin.crba(model, data, np.zeros(n))
    for i, loc in enumerate(b.local):
        assert loc["M"] == pytest.approx(M0[i, i], rel=1e-12)


def test_modular_config_a_is_the_config_a_chain():
    mods = sim.build(scenario.shipped("modular_config_a")).plant.chain.arrays()
    ref = config_a_chain().arrays()
    for name in ("R0", "p0", "axis", "mass", "com", "inertia", "gravity"):
        np.testing.assert_allclose(getattr(mods, name), getattr(ref, name), rtol=0, atol=1e-15)


def test_modular_config_a_runs_the_closed_form_trajectory_over_the_paper_run():
    mods = sim.simulate(scenario.shipped("modular_config_a"))
    raw = scenario.shipped("paper_config_a").to_dict()
    closed = sim.simulate(scenario.from_dict(raw))
    raw["robot"]["model"] = "config_a_chain"
    chain = sim.simulate(scenario.from_dict(raw))
    assert mods.steps == closed.steps == 200_000
    assert np.array_equal(mods.q, chain.q) and np.array_equal(mods.u, chain.u)   # the same arm, bit for bit
    # the chain kernels against the closed form, across the fault: measured 2.2e-16 rad over 20 s
    assert np.max(np.abs(chain.q - closed.q)) <= 1e-8


def _modules_of(chain, joints):
    """A chain written back as joint and link modules (each link's end is the next joint's origin)."""
    links = chain.links
    mods = []
    for i, lk in enumerate(links):
        nxt = links[i + 1] if i + 1 < len(links) else None
        mods.append({"kind": "joint", "axis": lk.axis.tolist(), "friction": joints[i]["friction"]})
        mods.append({"kind": "link", "mass": lk.mass, "com": lk.com.tolist(), "inertia": lk.inertia.tolist(),
                     "offset": nxt.origin_xyz.tolist() if nxt else [0.0, 0.0, 0.0],
                     "twist": nxt.origin_rpy.tolist() if nxt else [0.0, 0.0, 0.0]})
    return {"modules": mods, "gravity": chain.gravity.tolist(),
            "base": {"xyz": links[0].origin_xyz.tolist(), "rpy": links[0].origin_rpy.tolist()}}


def test_config_b_from_modules_runs_the_models_trajectory_over_the_paper_run():
    sc = scenario.shipped("paper_config_b")
    raw = sc.to_dict()
    raw["robot"] = _modules_of(sim.build(sc).plant.chain, sc.joints)
    mods = scenario.from_dict(raw)
    assert mods.robot == "modules" and mods.n_joints == 4
    a, b = sim.build(mods).plant.chain.arrays(), sim.build(sc).plant.chain.arrays()
    for x, y in zip(a, b):
        assert np.array_equal(x, y)
    tm, tb = sim.simulate(mods), sim.simulate(sc)
    assert tm.steps == 200_000 and np.max(np.abs(tm.q - tb.q)) <= 1e-8


def test_link_modules_in_a_row_are_one_rigid_body():
    """Two link modules = one link with the composite mass, centre of mass and inertia."""
    j = JointSpec(axis=(0.0, 1.0, 0.0))
    a = LinkSpec(offset=(0.3, 0.0, 0.0), mass=2.0, com=(0.15, 0.0, 0.01), inertia=(0.002, 0.02, 0.02),
                 twist=(0.0, 0.0, 0.5))
    b = LinkSpec(offset=(0.2, 0.0, 0.0), mass=1.0, com=(0.1, 0.02, 0.0), inertia=(0.001, 0.005, 0.005))
    chain2 = assemble([j, a, b, j, LinkSpec(offset=(0.1, 0, 0), mass=0.5, com=(0.05, 0, 0),
                                                inertia=(0.001, 0.001, 0.001))])
    assert chain2.n == 2
    model = pin.Model()
    jid = model.addJoint(0, pin.JointModelRY(), pin.SE3.Identity(), "j1")
    model.appendBodyToJoint(jid, pin.Inertia(2.0, np.array([0.15, 0.0, 0.01]), np.diag([0.002, 0.02, 0.02])),
                            pin.SE3.Identity())
    Rb = pin.rpy.rpyToMatrix(0.0, 0.0, 0.5)
    end_a = pin.SE3(Rb, np.array([0.3, 0.0, 0.0]))
    model.appendBodyToJoint(jid, pin.Inertia(1.0, np.array([0.1, 0.02, 0.0]), np.diag([0.001, 0.005, 0.005])), end_a)
    end_b = end_a * pin.SE3(np.eye(3), np.array([0.2, 0.0, 0.0]))
    jid2 = model.addJoint(jid, pin.JointModelRY(), end_b, "j2")
    model.appendBodyToJoint(jid2, pin.Inertia(0.5, np.array([0.05, 0, 0]), np.eye(3) * 0.001), pin.SE3.Identity())
    model.gravity = pin.Motion(np.array([0.0, 0.0, -9.81]), np.zeros(3))
    ours = to_pinocchio(chain2)
    d1, d2 = model.createData(), ours.createData()
    rng = np.random.default_rng(3)
    for _ in range(10):
        q, dq, tau = rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2), rng.uniform(-5, 5, 2)
        assert _relerr(pin.aba(ours, d2, q, dq, tau), pin.aba(model, d1, q, dq, tau)) <= 1e-12
        assert _relerr(pin.crba(ours, d2, q), pin.crba(model, d1, q)) <= 1e-12


def test_rotor_inertia_through_the_gear_is_armature():
    d = scenario.shipped("modular_3dof").to_dict()
    d["robot"]["modules"][0].update(rotor_inertia=3e-5, gear_ratio=120.0)
    plant = sim.build(scenario.from_dict(d)).plant
    d["robot"]["modules"][0].update(rotor_inertia=0.0)
    bare = sim.build(scenario.from_dict(d)).plant
    assert plant.local_split()[0]["M"] - bare.local_split()[0]["M"] == pytest.approx(3e-5 * 120.0 ** 2, rel=1e-12)
    assert plant.local_split()[1]["M"] == bare.local_split()[1]["M"]


def test_urdf_arm_takes_the_urdf_effort_limits_and_the_module_caps_its_torque():
    sc = scenario.shipped("ur5_arm")
    assert [j["torque_limit"] for j in sc.joints] == [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]
    d = shortened(scenario.shipped("modular_3dof"), 0.3, onset=0.1).to_dict()
    d["robot"]["modules"][4]["torque_limit"] = 2.0    # modules 0, 2, 4 are the joint modules
    tr = sim.simulate(scenario.from_dict(d))
    assert np.max(np.abs(tr.u[:, 2])) == 2.0          # saturated, and never beyond
    assert np.max(np.abs(tr.u[:, 1])) > 2.0


@pytest.mark.parametrize("change, field", [
    (lambda m: m.pop(0), "robot.modules[0]"),                                   # starts with a link
    (lambda m: m.insert(1, copy.deepcopy(m[0])), "robot.modules[0]"),           # joint after joint
    (lambda m: m.pop(), "robot.modules[4]"),                                    # ends with a joint
    (lambda m: m[1].pop("mass"), "robot.modules[1].mass"),
    (lambda m: m[1].update(kind="elbow"), "robot.modules[1].kind"),
    (lambda m: m[1].update(inertia=[1.0, 2.0]), "robot.modules[1].inertia"),
    (lambda m: m[0].update(gear_ratio=0.0), "robot.modules[0].gear_ratio"),
    (lambda m: m[0].update(torque_limit=-1.0), "robot.modules[0].torque_limit"),
    (lambda m: m[0].update(axis=[0.0, 0.0, 0.0]), "robot.modules"),
])
def test_bad_module_chains_are_refused_naming_the_module(tmp_path, capsys, change, field):
    d = scenario.shipped("modular_3dof").to_dict()
    change(d["robot"]["modules"])
    path = tmp_path / "bad.toml"
    path.write_text(to_toml(d))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and field in err


def test_robot_needs_exactly_one_source(tmp_path, capsys):
    d = scenario.shipped("modular_3dof").to_dict()
    d["robot"]["model"] = "config_b"
    path = tmp_path / "two.toml"
    path.write_text(to_toml(d))
    assert main(["validate", str(path)]) == 2
    assert "exactly one of model, urdf, modules" in capsys.readouterr().err
    d = scenario.shipped("ur5_arm").to_dict()
    d["robot"]["urdf"] = "no_such_robot.urdf"
    path.write_text(to_toml(d))
    assert main(["validate", str(path)]) == 2
    assert "robot.urdf" in capsys.readouterr().err


def test_every_shipped_scenario_round_trips_through_to_dict():
    for name in scenario.SHIPPED:
        sc = scenario.shipped(name)
        again = scenario.from_dict(sc.to_dict(), sc.source)
        assert again.joints == sc.joints and again.robot_spec == sc.robot_spec and again.n_joints == sc.n_joints
