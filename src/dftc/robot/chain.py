"""Serial chain of revolute joints: the model, and its rigid-body dynamics.

The chain model is Eq (1) of the paper without the friction term,

    M(q) q̈ + C(q, q̇) q̇ + G(q) = u,

(the friction F(q, q̇) is added by the caller), where M(q) includes the joint
armatures (reflected rotor inertias) on its diagonal.  Every joint ``i`` rotates
link ``i`` relative to link ``i - 1`` (link 0 is the fixed base).  The frame
of link ``i`` is

    ^{i-1}T_i(q_i) = (R0_i Rot(axis_i, q_i), p0_i),

i.e. the fixed joint placement ``(R0_i, p0_i)`` in the parent link frame
followed by a rotation about the joint axis (expressed in the joint frame).
The centre of mass and the rotational inertia of link ``i`` are expressed
in the frame of link ``i``.

The compiled kernels work on the plain arrays returned by
:meth:`Chain.arrays` and on a caller-supplied float64 workspace of length
:func:`workspace_size` so that nothing is allocated per call.  Internally,
all spatial quantities are expressed in the base frame at the base origin
(Featherstone's spatial-vector notation, motion vectors ``[ω; v]`` and force
vectors ``[n; f]``).  One algorithm per module, all re-exported here:

- ``kinematics``: link frames, motion subspaces, body inertias;
- ``rnea``: inverse dynamics and G(q) (recursive Newton-Euler);
- ``crba``: M(q) (composite rigid body);
- ``coriolis``: ∂M/∂q and C(q, q̇) (Christoffel symbols);
- ``aba``: forward dynamics (articulated body);
- ``workspace`` and ``spatial``: the workspace layout and the small algebra.

This module holds the model, the dense reference forward dynamics (RNEA + CRBA
+ Cholesky), the energies and the Pinocchio export.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit

from .aba import forward_dynamics
from .coriolis import coriolis_matrix, mass_matrix_derivatives
from .crba import _composite_core, mass_matrix
from .kinematics import _kinematics_and_inertias, forward_kinematics
from .rnea import _rnea_core, gravity_vector, rnea
from .workspace import _offsets, workspace_size

__all__ = [
    "Link",
    "Chain",
    "ChainArrays",
    "rpy_to_matrix",
    "workspace_size",
    "forward_kinematics",
    "rnea",
    "gravity_vector",
    "mass_matrix",
    "forward_dynamics",
    "forward_dynamics_crba",
    "mass_matrix_derivatives",
    "coriolis_matrix",
    "kinetic_energy",
    "potential_energy",
    "to_pinocchio",
]


# ---------------------------------------------------------------------------
# Model description
# ---------------------------------------------------------------------------


def rpy_to_matrix(rpy) -> np.ndarray:
    """Rotation matrix of URDF roll-pitch-yaw angles: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (float(v) for v in rpy)
    cr, sr = np.cos(r), np.sin(r)
    cp, sp = np.cos(p), np.sin(p)
    cy, sy = np.cos(y), np.sin(y)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


def _vec3(value, name: str) -> np.ndarray:
    arr = np.array(value, dtype=np.float64)
    if arr.shape != (3,):
        raise ValueError(f"Link.{name} must have shape (3,), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"Link.{name} must be finite, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Link:
    """One revolute joint and the rigid link it moves.

    Attributes
    ----------
    origin_xyz : (3,) position of the joint frame in the parent link frame [m].
    origin_rpy : (3,) roll-pitch-yaw of the joint frame in the parent frame
        (URDF convention, R = Rz(yaw) Ry(pitch) Rx(roll)) [rad].
    axis : (3,) joint axis in the joint frame (normalised on construction).
    mass : link mass [kg], > 0.
    com : (3,) centre of mass in the link frame [m].
    inertia : (3, 3) rotational inertia about the centre of mass, in the link
        frame [kg m^2]; symmetric positive definite, principal moments
        satisfying the triangle inequality.
    armature : joint armature [kg m^2], >= 0: the rotor inertia reflected
        through the gear (J_rotor * gear_ratio^2), added to the diagonal of
        M(q); it adds ½ armature q̇² to the kinetic energy.
    """

    origin_xyz: np.ndarray
    origin_rpy: np.ndarray
    axis: np.ndarray
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    armature: float = 0.0

    def __post_init__(self) -> None:
        xyz = _vec3(self.origin_xyz, "origin_xyz")
        rpy = _vec3(self.origin_rpy, "origin_rpy")
        axis = np.array(_vec3(self.axis, "axis"))
        norm = float(np.linalg.norm(axis))
        if not norm > 1e-12:
            raise ValueError(f"Link.axis must be a nonzero vector, got {axis.tolist()}")
        axis = axis / norm
        axis.setflags(write=False)
        mass = float(self.mass)
        if not (np.isfinite(mass) and mass > 0.0):
            raise ValueError(f"Link.mass must be positive and finite, got {mass!r}")
        com = _vec3(self.com, "com")
        inertia = np.array(self.inertia, dtype=np.float64)
        if inertia.shape != (3, 3):
            raise ValueError(f"Link.inertia must have shape (3, 3), got {inertia.shape}")
        if not np.all(np.isfinite(inertia)):
            raise ValueError("Link.inertia must be finite")
        scale = max(float(np.max(np.abs(inertia))), 1e-300)
        if np.max(np.abs(inertia - inertia.T)) > 1e-10 * scale:
            raise ValueError("Link.inertia must be symmetric")
        inertia = 0.5 * (inertia + inertia.T)
        eig = np.linalg.eigvalsh(inertia)
        if not eig[0] > 0.0:
            raise ValueError(
                f"Link.inertia must be positive definite, eigenvalues {eig.tolist()}"
            )
        if eig[2] > eig[0] + eig[1] + 1e-12 * float(np.sum(eig)):
            raise ValueError(
                "Link.inertia principal moments violate the triangle inequality "
                f"({eig.tolist()})"
            )
        inertia.setflags(write=False)
        try:
            armature = float(self.armature)
        except (TypeError, ValueError):
            raise ValueError(f"Link.armature must be a number, got {self.armature!r}") from None
        if not (np.isfinite(armature) and armature >= 0.0):
            raise ValueError(f"Link.armature must be nonnegative and finite, got {armature!r}")
        for name, value in (
            ("origin_xyz", xyz),
            ("origin_rpy", rpy),
            ("axis", axis),
            ("mass", mass),
            ("com", com),
            ("inertia", inertia),
            ("armature", armature),
        ):
            object.__setattr__(self, name, value)

    @property
    def origin_rotation(self) -> np.ndarray:
        """Rotation of the joint frame in the parent link frame (3, 3)."""
        return rpy_to_matrix(self.origin_rpy)


class ChainArrays(NamedTuple):
    """Contiguous float64 arrays describing a chain, the inputs of the kernels."""

    R0: np.ndarray  # (n, 3, 3) joint-frame rotations in the parent frame
    p0: np.ndarray  # (n, 3) joint-frame origins in the parent frame
    axis: np.ndarray  # (n, 3) unit joint axes in the joint frame
    mass: np.ndarray  # (n,) link masses
    com: np.ndarray  # (n, 3) centres of mass in the link frames
    inertia: np.ndarray  # (n, 3, 3) inertias about the com, link frames
    gravity: np.ndarray  # (3,) gravitational acceleration, base frame
    armature: np.ndarray  # (n,) joint armatures (reflected rotor inertias)


@dataclass(eq=False)
class Chain:
    """Serial chain of revolute joints with gravity ``gravity`` (base frame, m/s^2)."""

    links: tuple[Link, ...]
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    name: str = "chain"

    def __post_init__(self) -> None:
        self.links = tuple(self.links)
        if len(self.links) == 0:
            raise ValueError("Chain.links must contain at least one Link")
        for link in self.links:
            if not isinstance(link, Link):
                raise ValueError(f"Chain.links must contain Link objects, got {type(link)}")
        g = np.array(self.gravity, dtype=np.float64)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ValueError(f"Chain.gravity must be a finite (3,) vector, got {g!r}")
        self.gravity = g

    @property
    def n(self) -> int:
        """Number of joints (degrees of freedom)."""
        return len(self.links)

    def arrays(self) -> ChainArrays:
        """Pack the chain into contiguous float64 arrays for the compiled kernels."""
        L = self.links
        return ChainArrays(
            R0=np.ascontiguousarray([lk.origin_rotation for lk in L], dtype=np.float64),
            p0=np.ascontiguousarray([lk.origin_xyz for lk in L], dtype=np.float64),
            axis=np.ascontiguousarray([lk.axis for lk in L], dtype=np.float64),
            mass=np.ascontiguousarray([lk.mass for lk in L], dtype=np.float64),
            com=np.ascontiguousarray([lk.com for lk in L], dtype=np.float64),
            inertia=np.ascontiguousarray([lk.inertia for lk in L], dtype=np.float64),
            gravity=np.ascontiguousarray(self.gravity, dtype=np.float64).copy(),
            armature=np.ascontiguousarray([lk.armature for lk in L], dtype=np.float64),
        )

    def workspace(self) -> np.ndarray:
        """A fresh workspace array of length ``workspace_size(self.n)``."""
        return np.zeros(workspace_size(self.n))


# ---------------------------------------------------------------------------
# Forward dynamics, dense reference (RNEA + CRBA + Cholesky)
# ---------------------------------------------------------------------------


@njit(cache=True, fastmath=False)
def _cholesky_solve_inplace(A, b, y):
    """Solve A y = b for SPD A; A is overwritten by its lower Cholesky factor.
    If A is not positive definite (or not finite), y is all NaN (nothing is raised)."""
    n = b.shape[0]
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= A[j, k] * A[j, k]
        if not d > 0.0:   # not positive definite (e.g. a non-finite q): no solution
            for i in range(n):
                y[i] = np.nan
            return
        d = np.sqrt(d)
        A[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= A[i, k] * y[k]
        y[i] = s / A[i, i]
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= A[k, i] * y[k]
        y[i] = s / A[i, i]


@njit(cache=True, fastmath=False)
def forward_dynamics_crba(
    R0, p0, axis, mass, com, inertia, gravity, armature, q, dq, tau, ddq_out, work
):
    """Forward dynamics by CRBA + Cholesky, O(n^3): the reference for :func:`forward_dynamics`.

    The bias C q̇ + G comes from RNEA with q̈ = 0, M + diag(armature) from
    CRBA, and the system is solved with an in-place Cholesky factorisation.
    Same arguments and result as :func:`forward_dynamics`.
    """
    n = q.shape[0]
    _, _, _, _, _, _, _, _, _, o_m, o_b, _, _ = _offsets(n)
    Mw = work[o_m : o_m + n * n].reshape((n, n))
    b = work[o_b : o_b + n]
    _kinematics_and_inertias(R0, p0, axis, mass, com, inertia, q, work)
    _rnea_core(q, dq, dq, True, False, gravity, b, work)
    _composite_core(n, Mw, work)
    for i in range(n):
        Mw[i, i] += armature[i]
        b[i] = tau[i] - b[i]
    _cholesky_solve_inplace(Mw, b, ddq_out)


# ---------------------------------------------------------------------------
# Energies (plain numpy; used for verification)
# ---------------------------------------------------------------------------


def kinetic_energy(arrays: ChainArrays, q, dq) -> float:
    """Kinetic energy ½ q̇ᵀ (M(q) + diag(armature)) q̇ (links and reflected rotor inertias)."""
    q = np.ascontiguousarray(q, dtype=np.float64)
    dq = np.ascontiguousarray(dq, dtype=np.float64)
    n = q.shape[0]
    M = np.empty((n, n))
    mass_matrix(
        arrays.R0, arrays.p0, arrays.axis, arrays.mass, arrays.com, arrays.inertia,
        arrays.armature, q, M, np.zeros(workspace_size(n)),
    )
    return 0.5 * float(dq @ M @ dq)


def potential_energy(arrays: ChainArrays, q) -> float:
    """Gravitational potential energy −Σ_i m_i gᵀ c_i(q) (zero at the base origin)."""
    q = np.ascontiguousarray(q, dtype=np.float64)
    n = q.shape[0]
    Rw = np.empty((n, 3, 3))
    pw = np.empty((n, 3))
    forward_kinematics(arrays.R0, arrays.p0, arrays.axis, q, Rw, pw)
    c = pw + np.einsum("ijk,ik->ij", Rw, arrays.com)
    return -float(np.sum(arrays.mass * (c @ arrays.gravity)))


# ---------------------------------------------------------------------------
# Pinocchio export (test-only dependency)
# ---------------------------------------------------------------------------


def to_pinocchio(chain: Chain):
    """Build an equivalent ``pinocchio.Model`` (revolute joints, same inertias, armatures and gravity)."""
    import pinocchio as pin

    model = pin.Model()
    model.name = chain.name
    parent = 0
    for i, link in enumerate(chain.links):
        placement = pin.SE3(link.origin_rotation, np.asarray(link.origin_xyz, dtype=np.float64))
        a = np.asarray(link.axis, dtype=np.float64)
        if np.allclose(a, [1.0, 0.0, 0.0], rtol=0.0, atol=1e-15):
            joint = pin.JointModelRX()
        elif np.allclose(a, [0.0, 1.0, 0.0], rtol=0.0, atol=1e-15):
            joint = pin.JointModelRY()
        elif np.allclose(a, [0.0, 0.0, 1.0], rtol=0.0, atol=1e-15):
            joint = pin.JointModelRZ()
        else:
            joint = pin.JointModelRevoluteUnaligned(a.copy())
        jid = model.addJoint(parent, joint, placement, f"joint{i + 1}")
        inertia = pin.Inertia(
            float(link.mass),
            np.asarray(link.com, dtype=np.float64).copy(),
            np.asarray(link.inertia, dtype=np.float64).copy(),
        )
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        parent = jid
    model.gravity = pin.Motion(np.asarray(chain.gravity, dtype=np.float64).copy(), np.zeros(3))
    model.armature = np.array([float(link.armature) for link in chain.links], dtype=np.float64)
    return model
