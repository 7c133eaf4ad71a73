"""Serial-chain dynamics kernels against Pinocchio and structural properties."""

from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

import dataclasses  # noqa: E402

from dftc.robot.chain import (  # noqa: E402
    Chain,
    ChainArrays,
    Link,
    coriolis_matrix,
    forward_dynamics,
    forward_dynamics_crba,
    gravity_vector,
    kinetic_energy,
    mass_matrix,
    mass_matrix_derivatives,
    potential_energy,
    rnea,
    rpy_to_matrix,
    to_pinocchio,
    workspace_size,
)
from dftc.robot.closed_form import config_a_chain  # noqa: E402
from dftc.robot.config_b import config_b_chain  # noqa: E402
from helpers import rk4

N_STATES = 20
RTOL = 1e-9
FLOOR = 1e-12


def random_link(rng: np.random.Generator) -> Link:
    second_moments = rng.uniform(1e-3, 5e-2, size=3)
    principal = np.array(
        [
            second_moments[1] + second_moments[2],
            second_moments[0] + second_moments[2],
            second_moments[0] + second_moments[1],
        ]
    )
    R = rpy_to_matrix(rng.uniform(-np.pi, np.pi, size=3))
    return Link(
        origin_xyz=rng.normal(scale=0.2, size=3),
        origin_rpy=rng.uniform(-np.pi, np.pi, size=3),
        axis=rng.normal(size=3),
        mass=rng.uniform(0.5, 3.0),
        com=rng.normal(scale=0.1, size=3),
        inertia=R @ np.diag(principal) @ R.T,
    )


def random_chain(n: int, seed: int) -> Chain:
    rng = np.random.default_rng(seed)
    links = tuple(random_link(rng) for _ in range(n))
    g = rng.normal(size=3)
    g *= 9.81 / np.linalg.norm(g)
    return Chain(links=links, gravity=g, name=f"random{n}")


def with_armature(chain: Chain, seed: int) -> Chain:
    """The chain with a random armature on every joint, of the order of the link inertias."""
    rng = np.random.default_rng(seed)
    links = tuple(
        dataclasses.replace(lk, armature=float(rng.uniform(0.005, 0.5))) for lk in chain.links
    )
    return Chain(links=links, gravity=chain.gravity, name=chain.name + "_armature")


SEEDS = {
    "config_a": 101,
    "config_b": 102,
    "random3": 103,
    "random7": 104,
    "config_b_armature": 105,
    "random7_armature": 106,
}

CHAINS = {
    "config_a": config_a_chain,
    "config_b": config_b_chain,
    "random3": lambda: random_chain(3, seed=3),
    "random7": lambda: random_chain(7, seed=7),
    "config_b_armature": lambda: with_armature(config_b_chain(), seed=1),
    "random7_armature": lambda: with_armature(random_chain(7, seed=7), seed=2),
}


def relerr(value, ref) -> float:
    value = np.asarray(value)
    ref = np.asarray(ref)
    return float(np.linalg.norm(value - ref) / max(np.linalg.norm(ref), FLOOR))


def states(n: int, seed: int, count: int = N_STATES):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield (
            rng.uniform(-np.pi, np.pi, size=n),
            rng.normal(scale=2.0, size=n),
            rng.normal(scale=5.0, size=n),
            rng.normal(scale=10.0, size=n),
        )


@pytest.mark.parametrize("name", sorted(CHAINS))
def test_against_pinocchio(name):
    chain = CHAINS[name]()
    A = chain.arrays()
    n = chain.n
    model = to_pinocchio(chain)
    data = model.createData()
    assert model.nq == n and model.nv == n
    np.testing.assert_array_equal(model.armature, A.armature)
    work = np.zeros(workspace_size(n))
    tau = np.empty(n)
    M = np.empty((n, n))
    ddq_out = np.empty(n)
    G = np.empty(n)
    for q, dq, ddq, u in states(n, seed=SEEDS[name]):
        rnea(A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, A.gravity, A.armature, q, dq, ddq, tau, work)
        assert relerr(tau, pin.rnea(model, data, q, dq, ddq)) <= RTOL

        mass_matrix(A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, A.armature, q, M, work)
        Mp = np.triu(pin.crba(model, data, q))
        Mp = Mp + np.triu(Mp, 1).T
        assert relerr(M, Mp) <= RTOL
        assert np.array_equal(M, M.T)

        forward_dynamics(
            A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, A.gravity, A.armature, q, dq, u, ddq_out, work
        )
        assert relerr(ddq_out, pin.aba(model, data, q, dq, u)) <= RTOL

        gravity_vector(A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, A.gravity, q, G, work)
        assert relerr(G, pin.computeGeneralizedGravity(model, data, q)) <= RTOL


@pytest.mark.parametrize("name", sorted(CHAINS))
def test_zero_gravity_matches_pinocchio(name):
    chain = CHAINS[name]()
    A = chain.arrays()
    n = chain.n
    model = to_pinocchio(chain)
    model.gravity = pin.Motion.Zero()
    data = model.createData()
    work = np.zeros(workspace_size(n))
    tau = np.empty(n)
    for q, dq, ddq, _ in states(n, seed=11, count=5):
        rnea(A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, np.zeros(3), A.armature, q, dq, ddq, tau, work)
        assert relerr(tau, pin.rnea(model, data, q, dq, ddq)) <= RTOL


def _mass(A, q, work):
    n = q.shape[0]
    M = np.empty((n, n))
    mass_matrix(A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, A.armature, q, M, work)
    return M


@pytest.mark.parametrize(
    "chain_factory", [config_b_chain, lambda: random_chain(5, seed=5)], ids=["config_b", "random5"]
)
def test_coriolis_matrix_properties(chain_factory):
    chain = chain_factory()
    A = chain.arrays()
    n = chain.n
    work = np.zeros(workspace_size(n))
    C = np.empty((n, n))
    dM = np.empty((n, n, n))
    zeros = np.zeros(n)
    t_vel = np.empty(n)
    t_static = np.empty(n)
    h = 1e-6
    for q, dq, _, _ in states(n, seed=21, count=10):
        coriolis_matrix(A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, q, dq, C, work)
        # C dq is the velocity part of RNEA (no gravity)
        rnea(A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, np.zeros(3), A.armature, q, dq, zeros, t_vel, work)
        rnea(A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, np.zeros(3), A.armature, q, zeros, zeros, t_static, work)
        assert relerr(C @ dq, t_vel - t_static) <= RTOL
        # analytic dM/dq_k against central differences of the CRBA
        mass_matrix_derivatives(A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, q, dM, work)
        for k in range(n):
            e = np.zeros(n)
            e[k] = h
            fd = (_mass(A, q + e, work) - _mass(A, q - e, work)) / (2 * h)
            assert np.max(np.abs(dM[:, :, k] - fd)) <= 1e-7
        # Mdot - 2C skew-symmetric, Mdot by a central difference along dq
        Mdot = (_mass(A, q + h * dq, work) - _mass(A, q - h * dq, work)) / (2 * h)
        N = Mdot - 2.0 * C
        scale = max(np.linalg.norm(Mdot), np.linalg.norm(C), 1.0)
        assert np.max(np.abs(N + N.T)) <= 1e-7 * scale
        # exact skew-symmetry with the analytic Mdot
        N = np.einsum("ijk,k->ij", dM, dq) - 2.0 * C
        assert np.max(np.abs(N + N.T)) <= 1e-12 * scale



@pytest.mark.parametrize("n", range(1, 13))
@pytest.mark.parametrize("armature", [False, True], ids=["no_armature", "armature"])
def test_aba_against_pinocchio_and_crba(n, armature):
    """The O(n) ABA against Pinocchio's aba and against CRBA + Cholesky, n = 1..12."""
    chain = random_chain(n, seed=1000 + n)
    if armature:
        chain = with_armature(chain, seed=2000 + n)
    A = chain.arrays()
    assert np.all(A.armature > 0.0) if armature else np.all(A.armature == 0.0)
    model = to_pinocchio(chain)
    data = model.createData()
    work = np.zeros(workspace_size(n))
    ddq = np.empty(n)
    ddq_crba = np.empty(n)
    tau = np.empty(n)
    M = np.empty((n, n))
    for q, dq, acc, u in states(n, seed=3000 + n, count=10):
        forward_dynamics(*A, q, dq, u, ddq, work)
        forward_dynamics_crba(*A, q, dq, u, ddq_crba, work)
        ref = pin.aba(model, data, q, dq, u)
        assert relerr(ddq, ref) <= RTOL
        assert relerr(ddq_crba, ref) <= RTOL
        assert relerr(ddq, ddq_crba) <= RTOL
        # the same armature in the other kernels
        mass_matrix(A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, A.armature, q, M, work)
        Mp = np.triu(pin.crba(model, data, q))
        assert relerr(M, Mp + np.triu(Mp, 1).T) <= RTOL
        rnea(*A, q, dq, acc, tau, work)
        assert relerr(tau, pin.rnea(model, data, q, dq, acc)) <= RTOL
        # inverse of the forward dynamics
        rnea(*A, q, dq, ddq, tau, work)
        assert relerr(tau, u) <= RTOL


def test_armature_enters_the_diagonal_of_the_mass_matrix():
    chain = with_armature(random_chain(5, seed=5), seed=9)
    bare = Chain(
        links=tuple(dataclasses.replace(lk, armature=0.0) for lk in chain.links),
        gravity=chain.gravity,
    )
    A, A0 = chain.arrays(), bare.arrays()
    n = chain.n
    work = np.zeros(workspace_size(n))
    zeros = np.zeros(n)
    t_acc, t_free = np.empty(n), np.empty(n)
    for q, dq, ddq, _ in states(n, seed=31, count=5):
        M = _mass(A, q, work)
        np.testing.assert_array_equal(M, _mass(A0, q, work) + np.diag(A.armature))
        # the torque of an acceleration is (M + diag(armature)) ddq
        rnea(*A, q, dq, ddq, t_acc, work)
        rnea(*A, q, dq, zeros, t_free, work)
        assert relerr(t_acc - t_free, M @ ddq) <= RTOL
        # ½ armature_i dq_i² in the kinetic energy
        extra = 0.5 * float(np.sum(A.armature * dq * dq))
        assert kinetic_energy(A, q, dq) == pytest.approx(kinetic_energy(A0, q, dq) + extra, rel=1e-12)


@pytest.mark.parametrize(
    "chain_factory",
    [
        config_a_chain,
        config_b_chain,
        lambda: with_armature(config_b_chain(), seed=4),
        lambda: with_armature(random_chain(5, seed=50), seed=5),
    ],
    ids=["config_a", "config_b", "config_b_armature", "random5_armature"],
)
def test_energy_conservation(chain_factory):
    chain = chain_factory()
    A = chain.arrays()
    n = chain.n
    work = np.zeros(workspace_size(n))
    tau = np.zeros(n)
    ddq = np.empty(n)

    def f(x):
        forward_dynamics(
            A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, A.gravity, A.armature, x[:n], x[n:], tau, ddq, work
        )
        return np.concatenate((x[n:], ddq))

    rng = np.random.default_rng(42)
    x0 = np.concatenate((rng.uniform(-1.0, 1.0, size=n), rng.uniform(-1.0, 1.0, size=n)))

    def energy(x):
        return kinetic_energy(A, x[:n], x[n:]) + potential_energy(A, x[:n])

    T0 = kinetic_energy(A, x0[:n], x0[n:])
    V0 = potential_energy(A, x0[:n])
    scale = abs(T0) + abs(V0)
    x1 = rk4(f, x0, 1e-4, 20000)
    assert abs(energy(x1) - energy(x0)) <= 1e-8 * scale
    assert np.linalg.norm(x1 - x0) > 1e-2  # the arm actually moved


def test_potential_energy_gradient_is_gravity():
    chain = config_b_chain()
    A = chain.arrays()
    n = chain.n
    work = np.zeros(workspace_size(n))
    G = np.empty(n)
    q = np.array([0.3, -0.7, 1.1, 0.4])
    gravity_vector(A.R0, A.p0, A.axis, A.mass, A.com, A.inertia, A.gravity, q, G, work)
    h = 1e-6
    grad = np.array(
        [
            (potential_energy(A, q + h * e) - potential_energy(A, q - h * e)) / (2 * h)
            for e in np.eye(n)
        ]
    )
    assert np.max(np.abs(grad - G)) <= 1e-7


def test_workspace_size():
    assert workspace_size(1) == 1 + 1 + 70
    assert workspace_size(4) == 64 + 16 + 280


def _link_kwargs(**overrides):
    kw = dict(
        origin_xyz=np.zeros(3),
        origin_rpy=np.zeros(3),
        axis=np.array([0.0, 0.0, 2.0]),
        mass=1.0,
        com=np.zeros(3),
        inertia=np.diag([0.01, 0.01, 0.01]),
    )
    kw.update(overrides)
    return kw


def test_link_normalises_axis():
    link = Link(**_link_kwargs())
    np.testing.assert_allclose(link.axis, [0.0, 0.0, 1.0])


def test_link_armature_defaults_to_zero_and_is_carried_last():
    assert Link(**_link_kwargs()).armature == 0.0
    link = Link(**_link_kwargs(armature=np.float32(0.25)))
    assert type(link.armature) is float and link.armature == 0.25
    A = Chain(links=(Link(**_link_kwargs()), link)).arrays()
    assert ChainArrays._fields == (
        "R0", "p0", "axis", "mass", "com", "inertia", "gravity", "armature"
    )
    np.testing.assert_array_equal(A.armature, [0.0, 0.25])
    assert A.armature.dtype == np.float64 and A.armature.flags.c_contiguous


@pytest.mark.parametrize(
    "overrides, field",
    [
        (dict(mass=-1.0), "mass"),
        (dict(mass=0.0), "mass"),
        (dict(inertia=np.diag([0.01, 0.01, -0.01])), "inertia"),
        (dict(inertia=np.diag([0.01, 0.01, 0.0])), "inertia"),
        (dict(inertia=np.diag([0.001, 0.001, 0.01])), "inertia"),  # triangle inequality
        (dict(inertia=np.array([[0.01, 0.001, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.01]])), "inertia"),
        (dict(axis=np.zeros(3)), "axis"),
        (dict(com=np.zeros(2)), "com"),
        (dict(armature=-1e-3), "armature"),
        (dict(armature=np.inf), "armature"),
        (dict(armature=np.nan), "armature"),
        (dict(armature="heavy"), "armature"),
    ],
)
def test_link_validation(overrides, field):
    with pytest.raises(ValueError, match=rf"Link\.{field}"):
        Link(**_link_kwargs(**overrides))
