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


@pytest.mark.parametrize("model", ["config_a_chain", "config_b"])
def test_local_terms_match_the_full_model_with_other_joints_at_zero(model):
    plant = build_plant(model, np.zeros((4 if model == "config_b" else 2, 5)))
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
            mass_matrix(a.R0, a.p0, a.axis, a.mass, a.com, a.inertia, q, M, work)
            local_g = s["grav_sin"] * np.sin(qi) + s["grav_cos"] * np.cos(qi) + s["grav_const"]
            assert local_g == pytest.approx(G[i], abs=1e-9)
            assert M[i, i] == pytest.approx(s["M"], rel=1e-12)   # M_ii does not depend on q_i
