"""Closed-form configuration A against the serial-chain kernels."""

from __future__ import annotations

import numpy as np
import pytest

from dftc.robot.chain import (
    coriolis_matrix,
    forward_dynamics,
    gravity_vector,
    kinetic_energy,
    mass_matrix,
    potential_energy,
    rnea,
    workspace_size,
)
from dftc.robot.closed_form import (
    PARAM_NAMES,
    config_a_chain,
    config_a_params,
    two_link_C,
    two_link_forward_dynamics,
    two_link_G,
    two_link_M,
    two_link_potential_energy,
)
from helpers import rk4


def random_states(count: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield (
            rng.uniform(-np.pi, np.pi, size=2),
            rng.normal(scale=3.0, size=2),
            rng.normal(scale=20.0, size=2),
        )


def closed_form(params, q, dq):
    M = np.empty((2, 2))
    C = np.empty((2, 2))
    G = np.empty(2)
    two_link_M(params, q, M)
    two_link_C(params, q, dq, C)
    two_link_G(params, q, G)
    return M, C, G


def test_params_order_and_values():
    assert PARAM_NAMES == ("m1", "lc1", "I1", "l1", "m2", "lc2", "I2", "g")
    np.testing.assert_array_equal(
        config_a_params(), [4.5, 0.2, 0.0333, 0.3, 3.0, 0.2, 0.0033, 9.8]
    )


def test_paper_coefficients():
    p = config_a_params()
    for q, dq, _ in random_states(20, seed=1):
        M, C, G = closed_form(p, q, dq)
        c2, s2 = np.cos(q[1]), np.sin(q[1])
        h = -0.18 * s2
        np.testing.assert_allclose(
            M,
            [[0.6066 + 0.36 * c2, 0.1233 + 0.18 * c2], [0.1233 + 0.18 * c2, 0.1233]],
            rtol=0,
            atol=1e-12,
        )
        np.testing.assert_allclose(
            C, [[h * dq[1], h * (dq[0] + dq[1])], [-h * dq[0], 0.0]], rtol=0, atol=1e-12
        )
        s1, s12 = np.sin(q[0]), np.sin(q[0] + q[1])
        np.testing.assert_allclose(
            G, [-17.64 * s1 - 5.88 * s12, -5.88 * s12], rtol=0, atol=1e-12
        )


def test_matches_chain():
    p = config_a_params()
    chain = config_a_chain(p)
    A = chain.arrays()
    work = np.zeros(workspace_size(2))
    Mc = np.empty((2, 2))
    Cc = np.empty((2, 2))
    Gc = np.empty(2)
    t_vel = np.empty(2)
    t_static = np.empty(2)
    zeros = np.zeros(2)
    for q, dq, u in random_states(20, seed=2):
        M, C, G = closed_form(p, q, dq)
        mass_matrix(A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, A.armature, q, Mc, work)
        gravity_vector(A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, A.gravity, q, Gc, work)
        rnea(A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, np.zeros(3), A.armature, q, dq, zeros, t_vel, work)
        rnea(A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, np.zeros(3), A.armature, q, zeros, zeros, t_static, work)
        coriolis_matrix(A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, q, dq, Cc, work)
        np.testing.assert_allclose(M, Mc, rtol=0, atol=1e-12)
        np.testing.assert_allclose(G, Gc, rtol=0, atol=1e-12)
        np.testing.assert_allclose(C @ dq, t_vel - t_static, rtol=0, atol=1e-12)
        # the closed form is the Christoffel-symbol C
        np.testing.assert_allclose(C, Cc, rtol=0, atol=1e-12)
        ddq = np.empty(2)
        ddq_c = np.empty(2)
        two_link_forward_dynamics(p, q, dq, u, ddq)
        forward_dynamics(A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, A.gravity, A.armature, q, dq, u, ddq_c, work)
        np.testing.assert_allclose(ddq, ddq_c, rtol=1e-11, atol=1e-11)
        # potential energies agree up to a constant (the chain's is zero at the base)
        assert abs(two_link_potential_energy(p, q) - potential_energy(A, q)) <= 1e-12


def test_forward_dynamics_inverts_inverse_dynamics():
    p = config_a_params()
    for q, dq, ddq in random_states(20, seed=3):
        M, C, G = closed_form(p, q, dq)
        tau = M @ ddq + C @ dq + G
        out = np.empty(2)
        two_link_forward_dynamics(p, q, dq, tau, out)
        np.testing.assert_allclose(out, ddq, rtol=1e-12, atol=1e-10)


def test_mass_matrix_spd():
    p = config_a_params()
    for q, dq, _ in random_states(50, seed=4):
        M, _, _ = closed_form(p, q, dq)
        assert np.array_equal(M, M.T)
        assert np.all(np.linalg.eigvalsh(M) > 0.0)


def test_mdot_minus_2c_skew():
    p = config_a_params()
    b = p[4] * p[3] * p[5]  # m2 l1 lc2
    hstep = 1e-6
    for q, dq, _ in random_states(20, seed=5):
        _, C, _ = closed_form(p, q, dq)
        h = -b * np.sin(q[1])
        Mdot = np.array([[2.0 * h * dq[1], h * dq[1]], [h * dq[1], 0.0]])
        N = Mdot - 2.0 * C
        np.testing.assert_allclose(N + N.T, 0.0, atol=1e-14)
        # and with Mdot from a central difference along dq
        Mp, _, _ = closed_form(p, q + hstep * dq, dq)
        Mm, _, _ = closed_form(p, q - hstep * dq, dq)
        N = (Mp - Mm) / (2.0 * hstep) - 2.0 * C
        np.testing.assert_allclose(N + N.T, 0.0, atol=1e-8)



@pytest.mark.parametrize("x0", [[0.4, -0.8, 1.0, -0.5], [2.5, 1.0, 0.0, 0.0]])
def test_energy_conservation_closed_form(x0):
    p = config_a_params()
    tau = np.zeros(2)
    ddq = np.empty(2)

    def f(x):
        two_link_forward_dynamics(p, x[:2], x[2:], tau, ddq)
        return np.concatenate((x[2:], ddq))

    def energy(x):
        M = np.empty((2, 2))
        two_link_M(p, x[:2], M)
        return 0.5 * x[2:] @ M @ x[2:] + two_link_potential_energy(p, x[:2])

    x0 = np.asarray(x0, dtype=np.float64)
    M0 = np.empty((2, 2))
    two_link_M(p, x0[:2], M0)
    scale = abs(0.5 * x0[2:] @ M0 @ x0[2:]) + abs(two_link_potential_energy(p, x0[:2]))
    x1 = rk4(f, x0, 1e-4, 20000)
    assert abs(energy(x1) - energy(x0)) <= 1e-8 * scale
    assert np.linalg.norm(x1 - x0) > 1e-2


def test_energy_conservation_chain_config_a():
    chain = config_a_chain()
    A = chain.arrays()
    work = np.zeros(workspace_size(2))
    tau = np.zeros(2)
    ddq = np.empty(2)

    def f(x):
        forward_dynamics(
            A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, A.gravity, A.armature, x[:2], x[2:], tau, ddq, work
        )
        return np.concatenate((x[2:], ddq))

    x0 = np.array([0.4, -0.8, 1.0, -0.5])
    e0 = kinetic_energy(A, x0[:2], x0[2:]) + potential_energy(A, x0[:2])
    scale = abs(kinetic_energy(A, x0[:2], x0[2:])) + abs(potential_energy(A, x0[:2]))
    x1 = rk4(f, x0, 1e-4, 20000)
    e1 = kinetic_energy(A, x1[:2], x1[2:]) + potential_energy(A, x1[:2])
    assert abs(e1 - e0) <= 1e-8 * scale
