"""The module-local terms of Eq (2) for every shipped model."""
import numpy as np
import pytest

from dftc.robot.chain import gravity_vector, mass_matrix, workspace_size
from dftc.robot.plant import build_plant


def test_config_a_local_terms_are_the_closed_form_ones():
    split = build_plant("config_a", np.zeros((2, 5))).local_split()
    assert split[0]["M"] == pytest.approx(0.9666, abs=1e-12)      # M_11(q2 = 0)
    assert split[1]["M"] == pytest.approx(0.1233, abs=1e-12)
    assert split[0]["grav_sin"] == pytest.approx(-23.52, abs=1e-9)  # -17.64 - 5.88
    assert split[1]["grav_sin"] == pytest.approx(-5.88, abs=1e-9)
    for s in split:
        assert s["grav_cos"] == pytest.approx(0.0, abs=1e-9)
        assert s["grav_const"] == pytest.approx(0.0, abs=1e-9)


def _plant(name):
    """A named model's plant, or the plant a shipped scenario builds (modules, URDF)."""
    if name in ("config_a_chain", "config_b"):
        return build_plant(name, np.zeros((4 if name == "config_b" else 2, 5)))
    from dftc.io import scenario
    from dftc.engine import sim
    return sim.build(scenario.shipped(name)).plant


@pytest.mark.parametrize("model", ["config_a_chain", "config_b", "modular_3dof", "modular_5dof", "modular_6dof",
                                   "ur5_arm", "panda_arm"])
def test_local_terms_match_the_full_model_with_other_joints_at_zero(model):
    plant = _plant(model)
    a = plant.chain.arrays()
    n = plant.n
    work = np.zeros(workspace_size(n))
    M, G = np.zeros((n, n)), np.zeros(n)
    rng = np.random.default_rng(3)
    for i, s in enumerate(plant.local_split()):
        for qi in rng.uniform(-3, 3, 5):
            q = np.zeros(n)
            q[i] = qi
            gravity_vector(a.R0, a.p0, a.axis, a.mass, a.com, a.inertia, a.gravity, q, G, work)
            mass_matrix(a.R0, a.p0, a.axis, a.mass, a.com, a.inertia, a.armature, q, M, work)
            local_g = s["grav_sin"] * np.sin(qi) + s["grav_cos"] * np.cos(qi) + s["grav_const"]
            assert local_g == pytest.approx(G[i], abs=1e-9)
            assert M[i, i] == pytest.approx(s["M"], rel=1e-12)   # M_ii does not depend on q_i


def _plant_with_armature(seed: int = 4):
    """Configuration B with a nonzero armature on every joint, as a chain plant."""
    import dataclasses

    from dftc.robot.chain import Chain
    from dftc.robot.config_b import config_b_chain
    from dftc.robot.plant import CHAIN, Plant

    base = config_b_chain()
    rng = np.random.default_rng(seed)
    links = tuple(dataclasses.replace(lk, armature=float(rng.uniform(0.01, 0.3))) for lk in base.links)
    chain = Chain(links=links, gravity=base.gravity, name="config_b_armature")
    return Plant("config_b_armature", CHAIN, chain, np.zeros(8), np.zeros((chain.n, 5))), base


def test_local_mass_includes_the_armature():
    plant, base = _plant_with_armature()
    bare = build_plant("config_b", np.zeros((4, 5))).local_split()
    arm = plant.chain.arrays().armature
    for i, (s, s0) in enumerate(zip(plant.local_split(), bare)):
        assert s["M"] == pytest.approx(s0["M"] + arm[i], rel=1e-12)
        for key in ("grav_sin", "grav_cos", "grav_const"):  # gravity does not see the armature
            assert s[key] == s0[key]


def test_compiled_plant_carries_the_armature_into_the_accelerations():
    from dftc.robot.chain import forward_dynamics_crba
    from dftc.robot.plant import accelerations

    plant, _ = _plant_with_armature()
    cf, chain = plant.compiled()
    A = plant.chain.arrays()
    assert len(chain) == len(A)
    for got, want in zip(chain, A):
        np.testing.assert_array_equal(got, want)
    n = plant.n
    work = plant.workspace()
    ddq, ref = np.empty(n), np.empty(n)
    rng = np.random.default_rng(5)
    for _ in range(5):
        q, dq, tau = rng.uniform(-3, 3, n), rng.normal(size=n), rng.normal(scale=5.0, size=n)
        accelerations(cf, chain, work, plant.friction, q, dq, tau, ddq)
        forward_dynamics_crba(*A, q, dq, tau, ref, np.zeros(workspace_size(n)))
        np.testing.assert_allclose(ddq, ref, rtol=1e-10, atol=1e-12)
        np.testing.assert_array_equal(work[-n:], tau)   # zero friction: net torque = tau
