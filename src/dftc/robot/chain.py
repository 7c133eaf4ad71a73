"""Rigid-body dynamics of a serial chain of revolute joints.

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
vectors ``[n; f]``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit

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
# Workspace layout
# ---------------------------------------------------------------------------
#
# Offsets (in float64 entries) into the flat workspace, per joint count n:
#   Rw  9n   world rotation of every link frame
#   pw  3n   world origin of every link frame
#   S   6n   joint motion subspaces [z; p x z] (base frame, base origin)
#   Ib 13n   body spatial inertias (m, h = m c, Ibar about the base origin)
#   Ic 13n   composite spatial inertias (same packing)
#   v   6n   spatial velocities
#   a   6n   spatial accelerations
#   f   6n   spatial forces
#   F   6n   Ic_j S_j
#   M   n^2  mass matrix / Cholesky factor (forward_dynamics_crba)
#   b   n    bias torques
#   x   n    scratch vector
#   dM  n^3  dM_ij/dq_k
#
# forward_dynamics (ABA) reuses the blocks as: S, Ib (first 10 of 13 per link:
# m, h, the 6 upper entries of Ibar), v <- c_i (velocity-product accelerations),
# a <- p_i (bias forces), f <- U_i, b <- 1/D_i, x <- u_i.


def workspace_size(n: int) -> int:
    """Length of the float64 workspace needed by the kernels: n^3 + n^2 + 70 n."""
    n = int(n)
    return n * n * n + n * n + 70 * n


@njit(cache=True, fastmath=False)
def _offsets(n):
    o_rw = 0
    o_pw = o_rw + 9 * n
    o_s = o_pw + 3 * n
    o_ib = o_s + 6 * n
    o_ic = o_ib + 13 * n
    o_v = o_ic + 13 * n
    o_a = o_v + 6 * n
    o_f = o_a + 6 * n
    o_F = o_f + 6 * n
    o_m = o_F + 6 * n
    o_b = o_m + n * n
    o_x = o_b + n
    o_dm = o_x + n
    return o_rw, o_pw, o_s, o_ib, o_ic, o_v, o_a, o_f, o_F, o_m, o_b, o_x, o_dm


# ---------------------------------------------------------------------------
# Small spatial-algebra helpers
# ---------------------------------------------------------------------------


@njit(cache=True, fastmath=False)
def _motion_cross_dot(u, w, f):
    """(u x w) . f for motion vectors u, w and force vector f."""
    c0 = u[1] * w[2] - u[2] * w[1]
    c1 = u[2] * w[0] - u[0] * w[2]
    c2 = u[0] * w[1] - u[1] * w[0]
    c3 = u[1] * w[5] - u[2] * w[4] + u[4] * w[2] - u[5] * w[1]
    c4 = u[2] * w[3] - u[0] * w[5] + u[5] * w[0] - u[3] * w[2]
    c5 = u[0] * w[4] - u[1] * w[3] + u[3] * w[1] - u[4] * w[0]
    return c0 * f[0] + c1 * f[1] + c2 * f[2] + c3 * f[3] + c4 * f[4] + c5 * f[5]


@njit(cache=True, fastmath=False)
def _inertia_apply(I, u, out):
    """out = I u for a packed spatial inertia I = (m, h[3], Ibar[9])."""
    m = I[0]
    h0 = I[1]
    h1 = I[2]
    h2 = I[3]
    w0 = u[0]
    w1 = u[1]
    w2 = u[2]
    v0 = u[3]
    v1 = u[4]
    v2 = u[5]
    out[0] = I[4] * w0 + I[5] * w1 + I[6] * w2 + (h1 * v2 - h2 * v1)
    out[1] = I[7] * w0 + I[8] * w1 + I[9] * w2 + (h2 * v0 - h0 * v2)
    out[2] = I[10] * w0 + I[11] * w1 + I[12] * w2 + (h0 * v1 - h1 * v0)
    out[3] = m * v0 - (h1 * w2 - h2 * w1)
    out[4] = m * v1 - (h2 * w0 - h0 * w2)
    out[5] = m * v2 - (h0 * w1 - h1 * w0)


@njit(cache=True, fastmath=False)
def _dot6(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]


# ---------------------------------------------------------------------------
# Kinematics
# ---------------------------------------------------------------------------


@njit(cache=True, fastmath=False, inline="always")
def _rodrigues(a0, a1, a2, angle):
    """Rot(axis, angle) by Rodrigues' formula, row by row (axis a unit vector)."""
    s = np.sin(angle)
    c = np.cos(angle)
    t = 1.0 - c
    return (c + t * a0 * a0, t * a0 * a1 - s * a2, t * a0 * a2 + s * a1,
            t * a0 * a1 + s * a2, c + t * a1 * a1, t * a1 * a2 - s * a0,
            t * a0 * a2 - s * a1, t * a1 * a2 + s * a0, c + t * a2 * a2)


# Scalar 3 x 3 algebra for the unrolled ABA below: matrices are 9 numbers row by row, and each
# sum is taken in the same order everywhere (bit-identical to writing it out).
@njit(cache=True, fastmath=False, inline="always")
def _mat3_mul(a, b):
    """A B for 9-tuples."""
    return (a[0] * b[0] + a[1] * b[3] + a[2] * b[6], a[0] * b[1] + a[1] * b[4] + a[2] * b[7],
            a[0] * b[2] + a[1] * b[5] + a[2] * b[8],
            a[3] * b[0] + a[4] * b[3] + a[5] * b[6], a[3] * b[1] + a[4] * b[4] + a[5] * b[7],
            a[3] * b[2] + a[4] * b[5] + a[5] * b[8],
            a[6] * b[0] + a[7] * b[3] + a[8] * b[6], a[6] * b[1] + a[7] * b[4] + a[8] * b[7],
            a[6] * b[2] + a[7] * b[5] + a[8] * b[8])


@njit(cache=True, fastmath=False, inline="always")
def _mat3_vec(a, x0, x1, x2):
    """A x for a 9-tuple A."""
    return (a[0] * x0 + a[1] * x1 + a[2] * x2, a[3] * x0 + a[4] * x1 + a[5] * x2,
            a[6] * x0 + a[7] * x1 + a[8] * x2)


@njit(cache=True, fastmath=False, inline="always")
def _cross(a0, a1, a2, b0, b1, b2):
    """a x b."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True, fastmath=False, inline="always")
def _artic_apply(A00, A01, A02, A11, A12, A22, B00, B01, B02, B10, B11, B12, B20, B21, B22,
                 C00, C01, C02, C11, C12, C22, x0, x1, x2, x3, x4, x5):
    """[[A, B], [B^T, C]] x for the articulated inertia (A, C symmetric)."""
    return ((A00 * x0 + A01 * x1 + A02 * x2) + (B00 * x3 + B01 * x4 + B02 * x5),
            (A01 * x0 + A11 * x1 + A12 * x2) + (B10 * x3 + B11 * x4 + B12 * x5),
            (A02 * x0 + A12 * x1 + A22 * x2) + (B20 * x3 + B21 * x4 + B22 * x5),
            (B00 * x0 + B10 * x1 + B20 * x2) + (C00 * x3 + C01 * x4 + C02 * x5),
            (B01 * x0 + B11 * x1 + B21 * x2) + (C01 * x3 + C11 * x4 + C12 * x5),
            (B02 * x0 + B12 * x1 + B22 * x2) + (C02 * x3 + C12 * x4 + C22 * x5))


@njit(cache=True, fastmath=False)
def forward_kinematics(R0, p0, axis, q, Rw_out, pw_out):
    """World rotation Rw_out[i] (n,3,3) and origin pw_out[i] (n,3) of every link frame."""
    n = q.shape[0]
    for i in range(n):
        # Rodrigues rotation about the joint axis
        E00, E01, E02, E10, E11, E12, E20, E21, E22 = _rodrigues(axis[i, 0], axis[i, 1], axis[i, 2], q[i])
        # A = Rparent R0_i, P = pparent + Rparent p0_i
        if i == 0:
            for r in range(3):
                for k in range(3):
                    Rw_out[0, r, k] = R0[0, r, k]
                pw_out[0, r] = p0[0, r]
        else:
            for r in range(3):
                acc = pw_out[i - 1, r]
                for k in range(3):
                    acc += Rw_out[i - 1, r, k] * p0[i, k]
                pw_out[i, r] = acc
                for k in range(3):
                    Rw_out[i, r, k] = (
                        Rw_out[i - 1, r, 0] * R0[i, 0, k]
                        + Rw_out[i - 1, r, 1] * R0[i, 1, k]
                        + Rw_out[i - 1, r, 2] * R0[i, 2, k]
                    )
        for r in range(3):
            x0 = Rw_out[i, r, 0]
            x1 = Rw_out[i, r, 1]
            x2 = Rw_out[i, r, 2]
            Rw_out[i, r, 0] = x0 * E00 + x1 * E10 + x2 * E20
            Rw_out[i, r, 1] = x0 * E01 + x1 * E11 + x2 * E21
            Rw_out[i, r, 2] = x0 * E02 + x1 * E12 + x2 * E22


@njit(cache=True, fastmath=False)
def _kinematics_and_inertias(R0, p0, axis, mass, com, inertia, q, work):
    """Fill Rw, pw, S and the body spatial inertias Ib in the workspace."""
    n = q.shape[0]
    o_rw, o_pw, o_s, o_ib, _, _, _, _, _, _, _, _, _ = _offsets(n)
    Rw = work[o_rw : o_rw + 9 * n].reshape((n, 3, 3))
    pw = work[o_pw : o_pw + 3 * n].reshape((n, 3))
    S = work[o_s : o_s + 6 * n].reshape((n, 6))
    Ib = work[o_ib : o_ib + 13 * n].reshape((n, 13))
    forward_kinematics(R0, p0, axis, q, Rw, pw)
    for i in range(n):
        # joint axis in the world (the joint rotation leaves it unchanged)
        z0 = Rw[i, 0, 0] * axis[i, 0] + Rw[i, 0, 1] * axis[i, 1] + Rw[i, 0, 2] * axis[i, 2]
        z1 = Rw[i, 1, 0] * axis[i, 0] + Rw[i, 1, 1] * axis[i, 1] + Rw[i, 1, 2] * axis[i, 2]
        z2 = Rw[i, 2, 0] * axis[i, 0] + Rw[i, 2, 1] * axis[i, 1] + Rw[i, 2, 2] * axis[i, 2]
        px = pw[i, 0]
        py = pw[i, 1]
        pz = pw[i, 2]
        S[i, 0] = z0
        S[i, 1] = z1
        S[i, 2] = z2
        S[i, 3] = py * z2 - pz * z1
        S[i, 4] = pz * z0 - px * z2
        S[i, 5] = px * z1 - py * z0
        # centre of mass in the world
        c0 = px + Rw[i, 0, 0] * com[i, 0] + Rw[i, 0, 1] * com[i, 1] + Rw[i, 0, 2] * com[i, 2]
        c1 = py + Rw[i, 1, 0] * com[i, 0] + Rw[i, 1, 1] * com[i, 1] + Rw[i, 1, 2] * com[i, 2]
        c2 = pz + Rw[i, 2, 0] * com[i, 0] + Rw[i, 2, 1] * com[i, 1] + Rw[i, 2, 2] * com[i, 2]
        m = mass[i]
        Ib[i, 0] = m
        Ib[i, 1] = m * c0
        Ib[i, 2] = m * c1
        Ib[i, 3] = m * c2
        # Ibar = Rw Ic Rw^T + m (|c|^2 1 - c c^T)
        cc = c0 * c0 + c1 * c1 + c2 * c2
        for r in range(3):
            for k in range(3):
                acc = 0.0
                for u in range(3):
                    tmp = (
                        inertia[i, u, 0] * Rw[i, k, 0]
                        + inertia[i, u, 1] * Rw[i, k, 1]
                        + inertia[i, u, 2] * Rw[i, k, 2]
                    )
                    acc += Rw[i, r, u] * tmp
                Ib[i, 4 + 3 * r + k] = acc
        Ib[i, 4] += m * (cc - c0 * c0)
        Ib[i, 5] -= m * c0 * c1
        Ib[i, 6] -= m * c0 * c2
        Ib[i, 7] -= m * c1 * c0
        Ib[i, 8] += m * (cc - c1 * c1)
        Ib[i, 9] -= m * c1 * c2
        Ib[i, 10] -= m * c2 * c0
        Ib[i, 11] -= m * c2 * c1
        Ib[i, 12] += m * (cc - c2 * c2)


# ---------------------------------------------------------------------------
# Inverse dynamics (RNEA)
# ---------------------------------------------------------------------------


@njit(cache=True, fastmath=False)
def _rnea_core(q, dq, ddq, use_dq, use_ddq, gravity, tau_out, work):
    """RNEA on the kinematics/inertias already stored in ``work``."""
    n = q.shape[0]
    _, _, o_s, o_ib, _, o_v, o_a, o_f, _, _, _, _, _ = _offsets(n)
    S = work[o_s : o_s + 6 * n].reshape((n, 6))
    Ib = work[o_ib : o_ib + 13 * n].reshape((n, 13))
    v = work[o_v : o_v + 6 * n].reshape((n, 6))
    a = work[o_a : o_a + 6 * n].reshape((n, 6))
    f = work[o_f : o_f + 6 * n].reshape((n, 6))
    for i in range(n):
        qd = dq[i] if use_dq else 0.0
        qdd = ddq[i] if use_ddq else 0.0
        if i == 0:
            for k in range(6):
                v[0, k] = S[0, k] * qd
                a[0, k] = S[0, k] * qdd
            # base acceleration -g (fictitious upward acceleration)
            a[0, 3] -= gravity[0]
            a[0, 4] -= gravity[1]
            a[0, 5] -= gravity[2]
        else:
            for k in range(6):
                v[i, k] = v[i - 1, k] + S[i, k] * qd
                a[i, k] = a[i - 1, k] + S[i, k] * qdd
        if qd != 0.0:
            # a += (v_i x S_i) qd
            vi = v[i]
            si = S[i]
            a[i, 0] += qd * (vi[1] * si[2] - vi[2] * si[1])
            a[i, 1] += qd * (vi[2] * si[0] - vi[0] * si[2])
            a[i, 2] += qd * (vi[0] * si[1] - vi[1] * si[0])
            a[i, 3] += qd * (vi[1] * si[5] - vi[2] * si[4] + vi[4] * si[2] - vi[5] * si[1])
            a[i, 4] += qd * (vi[2] * si[3] - vi[0] * si[5] + vi[5] * si[0] - vi[3] * si[2])
            a[i, 5] += qd * (vi[0] * si[4] - vi[1] * si[3] + vi[3] * si[1] - vi[4] * si[0])
        # f_i = I a + v x* (I v)
        _inertia_apply(Ib[i], a[i], f[i])
        if use_dq:
            # [n; l] = I v
            Ii = Ib[i]
            vi = v[i]
            m = Ii[0]
            h0 = Ii[1]
            h1 = Ii[2]
            h2 = Ii[3]
            w0 = vi[0]
            w1 = vi[1]
            w2 = vi[2]
            u0 = vi[3]
            u1 = vi[4]
            u2 = vi[5]
            n0 = Ii[4] * w0 + Ii[5] * w1 + Ii[6] * w2 + (h1 * u2 - h2 * u1)
            n1 = Ii[7] * w0 + Ii[8] * w1 + Ii[9] * w2 + (h2 * u0 - h0 * u2)
            n2 = Ii[10] * w0 + Ii[11] * w1 + Ii[12] * w2 + (h0 * u1 - h1 * u0)
            l0 = m * u0 - (h1 * w2 - h2 * w1)
            l1 = m * u1 - (h2 * w0 - h0 * w2)
            l2 = m * u2 - (h0 * w1 - h1 * w0)
            # [w; u] x* [n; l] = [w x n + u x l; w x l]
            f[i, 0] += w1 * n2 - w2 * n1 + u1 * l2 - u2 * l1
            f[i, 1] += w2 * n0 - w0 * n2 + u2 * l0 - u0 * l2
            f[i, 2] += w0 * n1 - w1 * n0 + u0 * l1 - u1 * l0
            f[i, 3] += w1 * l2 - w2 * l1
            f[i, 4] += w2 * l0 - w0 * l2
            f[i, 5] += w0 * l1 - w1 * l0
    for i in range(n - 1, -1, -1):
        tau_out[i] = _dot6(S[i], f[i])
        if i > 0:
            for k in range(6):
                f[i - 1, k] += f[i, k]


@njit(cache=True, fastmath=False)
def rnea(R0, p0, axis, mass, com, inertia, gravity, armature, q, dq, ddq, tau_out, work):
    """Inverse dynamics by recursive Newton-Euler: tau = (M(q) + diag(armature)) q̈ + C(q, q̇) q̇ + G(q).

    Left-hand side of Eq (1) without friction; the armature term
    armature_i q̈_i is added to every joint torque.  ``gravity`` is the (3,)
    gravitational acceleration in the base frame, applied as the base
    acceleration -gravity; pass ``np.zeros(3)`` to evaluate without gravity
    (e.g. ``rnea(..., zeros3, armature, q, dq, zeros_n, ...)`` is the Coriolis /
    centripetal vector C(q, q̇) q̇).  Writes ``tau_out`` (n,); ``work`` has
    length ``workspace_size(n)``.
    """
    _kinematics_and_inertias(R0, p0, axis, mass, com, inertia, q, work)
    _rnea_core(q, dq, ddq, True, True, gravity, tau_out, work)
    for i in range(q.shape[0]):
        tau_out[i] += armature[i] * ddq[i]


@njit(cache=True, fastmath=False)
def gravity_vector(R0, p0, axis, mass, com, inertia, gravity, q, G_out, work):
    """Gravity torques G(q) of Eq (1) (= RNEA with q̇ = q̈ = 0); writes ``G_out`` (n,)."""
    _kinematics_and_inertias(R0, p0, axis, mass, com, inertia, q, work)
    _rnea_core(q, q, q, False, False, gravity, G_out, work)


# ---------------------------------------------------------------------------
# Mass matrix (CRBA)
# ---------------------------------------------------------------------------


@njit(cache=True, fastmath=False)
def _composite_core(n, M_out, work):
    """Composite inertias Ic, F_j = Ic_j S_j and M_ij = S_i . F_j (needs kinematics)."""
    _, _, o_s, o_ib, o_ic, _, _, _, o_F, _, _, _, _ = _offsets(n)
    S = work[o_s : o_s + 6 * n].reshape((n, 6))
    Ib = work[o_ib : o_ib + 13 * n].reshape((n, 13))
    Ic = work[o_ic : o_ic + 13 * n].reshape((n, 13))
    F = work[o_F : o_F + 6 * n].reshape((n, 6))
    for j in range(n - 1, -1, -1):
        for k in range(13):
            Ic[j, k] = Ib[j, k]
        if j < n - 1:
            for k in range(13):
                Ic[j, k] += Ic[j + 1, k]
        _inertia_apply(Ic[j], S[j], F[j])
    for j in range(n):
        for i in range(j + 1):
            mij = _dot6(S[i], F[j])
            M_out[i, j] = mij
            M_out[j, i] = mij


@njit(cache=True, fastmath=False)
def mass_matrix(R0, p0, axis, mass, com, inertia, armature, q, M_out, work):
    """Joint-space inertia matrix M(q) + diag(armature) of Eq (1) by the composite-rigid-body algorithm.

    Writes the full symmetric ``M_out`` (n, n).
    """
    n = q.shape[0]
    _kinematics_and_inertias(R0, p0, axis, mass, com, inertia, q, work)
    _composite_core(n, M_out, work)
    for i in range(n):
        M_out[i, i] += armature[i]


# ---------------------------------------------------------------------------
# Forward dynamics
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


@njit(cache=True, fastmath=False)
def forward_dynamics(R0, p0, axis, mass, com, inertia, gravity, armature, q, dq, tau, ddq_out, work):
    """Forward dynamics of Eq (1) without friction: q̈ = (M(q) + diag(armature))^{-1} (tau - C q̇ - G).

    Articulated-body algorithm (Featherstone), O(n), in base coordinates:
    every spatial quantity is expressed in the base frame at the base origin,
    so that the articulated inertia of a subtree is added to its parent
    without a change of frame.  Three passes:

    1. outward: link frames, motion subspaces S_i, body inertias I_i,
       velocities v_i, velocity-product accelerations c_i = v_i × S_i q̇_i and
       bias forces p_i = v_i ×* I_i v_i;
    2. inward: articulated inertias I^A_i = I_i + Σ_child (I^A - U D^-1 U^T),
       U_i = I^A_i S_i, D_i = S_i^T U_i + armature_i,
       u_i = tau_i - S_i^T p^A_i, with p^A_i = p_i + Σ_child (p^A + I^a c + U D^-1 u);
    3. outward: a_i = a_{i-1} + c_i + S_i q̈_i, q̈_i = D_i^-1 (u_i - U_i^T (a_{i-1} + c_i)),
       starting from the base acceleration -gravity.

    The running articulated inertia (a symmetric 6 × 6 matrix, 21 numbers)
    and its bias force are kept in local variables; the per-link values the
    later passes need are written to ``work`` (length ``workspace_size(n)``),
    so nothing is allocated.  Writes ``ddq_out`` (n,); if an articulated
    inertia D_i is not positive (e.g. a non-finite q) every entry is NaN, which
    the caller detects (it raises nothing inside compiled code).
    """
    n = q.shape[0]
    _, _, o_s, o_ib, _, o_c, o_p, o_u, _, _, o_d, o_x, _ = _offsets(n)
    # -- pass 1, outward.  Parent frame (R, p) and parent velocity [w; v].
    R = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    px = 0.0
    py = 0.0
    pz = 0.0
    w0 = 0.0
    w1 = 0.0
    w2 = 0.0
    v0 = 0.0
    v1 = 0.0
    v2 = 0.0
    for i in range(n):
        # joint frame A = R_parent R0_i at P = p_parent + R_parent p0_i
        A = _mat3_mul(R, (R0[i, 0, 0], R0[i, 0, 1], R0[i, 0, 2], R0[i, 1, 0], R0[i, 1, 1], R0[i, 1, 2],
                          R0[i, 2, 0], R0[i, 2, 1], R0[i, 2, 2]))
        e0, e1, e2 = _mat3_vec(R, p0[i, 0], p0[i, 1], p0[i, 2])
        px += e0
        py += e1
        pz += e2
        # joint rotation E = Rot(axis, q_i) (Rodrigues), link frame R = A E
        x0 = axis[i, 0]
        x1 = axis[i, 1]
        x2 = axis[i, 2]
        R = _mat3_mul(A, _rodrigues(x0, x1, x2, q[i]))
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = R
        # motion subspace S = [z; p x z], z the joint axis in the base frame
        z0, z1, z2 = _mat3_vec(R, x0, x1, x2)
        s0, s1, s2 = _cross(px, py, pz, z0, z1, z2)
        k = o_s + 6 * i
        work[k] = z0
        work[k + 1] = z1
        work[k + 2] = z2
        work[k + 3] = s0
        work[k + 4] = s1
        work[k + 5] = s2
        # body inertia about the base origin: m, h = m c, Ibar = R Ic R^T + m (|c|^2 1 - c c^T)
        m = mass[i]
        c0, c1, c2 = _mat3_vec(R, com[i, 0], com[i, 1], com[i, 2])
        c0 += px
        c1 += py
        c2 += pz
        J00 = inertia[i, 0, 0]
        J01 = inertia[i, 0, 1]
        J02 = inertia[i, 0, 2]
        J11 = inertia[i, 1, 1]
        J12 = inertia[i, 1, 2]
        J22 = inertia[i, 2, 2]
        T00, T01, T02, T10, T11, T12, T20, T21, T22 = _mat3_mul(R, (J00, J01, J02, J01, J11, J12, J02, J12, J22))
        h0 = m * c0
        h1 = m * c1
        h2 = m * c2
        I00 = (T00 * r00 + T01 * r01 + T02 * r02) + (h1 * c1 + h2 * c2)
        I01 = (T00 * r10 + T01 * r11 + T02 * r12) - h0 * c1
        I02 = (T00 * r20 + T01 * r21 + T02 * r22) - h0 * c2
        I11 = (T10 * r10 + T11 * r11 + T12 * r12) + (h0 * c0 + h2 * c2)
        I12 = (T10 * r20 + T11 * r21 + T12 * r22) - h1 * c2
        I22 = (T20 * r20 + T21 * r21 + T22 * r22) + (h0 * c0 + h1 * c1)
        k = o_ib + 13 * i
        work[k] = m
        work[k + 1] = h0
        work[k + 2] = h1
        work[k + 3] = h2
        work[k + 4] = I00
        work[k + 5] = I01
        work[k + 6] = I02
        work[k + 7] = I11
        work[k + 8] = I12
        work[k + 9] = I22
        # joint velocity S q̇_i and c_i = v_parent x S q̇_i
        qd = dq[i]
        j0 = z0 * qd
        j1 = z1 * qd
        j2 = z2 * qd
        j3 = s0 * qd
        j4 = s1 * qd
        j5 = s2 * qd
        k = o_c + 6 * i
        work[k], work[k + 1], work[k + 2] = _cross(w0, w1, w2, j0, j1, j2)
        t0, t1, t2 = _cross(w0, w1, w2, j3, j4, j5)
        u0, u1, u2 = _cross(v0, v1, v2, j0, j1, j2)
        work[k + 3] = t0 + u0
        work[k + 4] = t1 + u1
        work[k + 5] = t2 + u2
        w0 += j0
        w1 += j1
        w2 += j2
        v0 += j3
        v1 += j4
        v2 += j5
        # bias force p = v x* (I v), I v = [n; l]
        n0, n1, n2 = _mat3_vec((I00, I01, I02, I01, I11, I12, I02, I12, I22), w0, w1, w2)
        t0, t1, t2 = _cross(h0, h1, h2, v0, v1, v2)
        n0 += t0
        n1 += t1
        n2 += t2
        t0, t1, t2 = _cross(h0, h1, h2, w0, w1, w2)
        l0 = m * v0 - t0
        l1 = m * v1 - t1
        l2 = m * v2 - t2
        k = o_p + 6 * i
        t0, t1, t2 = _cross(w0, w1, w2, n0, n1, n2)
        u0, u1, u2 = _cross(v0, v1, v2, l0, l1, l2)
        work[k] = t0 + u0
        work[k + 1] = t1 + u1
        work[k + 2] = t2 + u2
        work[k + 3], work[k + 4], work[k + 5] = _cross(w0, w1, w2, l0, l1, l2)
    # -- pass 2, inward.  The articulated inertia [[A, B], [B^T, C]] (A, C symmetric) and bias
    # force P of link i; on entry they hold the child's contribution I^a, p^a (zero for the tip).
    A00 = 0.0
    A01 = 0.0
    A02 = 0.0
    A11 = 0.0
    A12 = 0.0
    A22 = 0.0
    B00 = 0.0
    B01 = 0.0
    B02 = 0.0
    B10 = 0.0
    B11 = 0.0
    B12 = 0.0
    B20 = 0.0
    B21 = 0.0
    B22 = 0.0
    C00 = 0.0
    C01 = 0.0
    C02 = 0.0
    C11 = 0.0
    C12 = 0.0
    C22 = 0.0
    P0 = 0.0
    P1 = 0.0
    P2 = 0.0
    P3 = 0.0
    P4 = 0.0
    P5 = 0.0
    for i in range(n - 1, -1, -1):
        # add the body inertia: A += Ibar, B += [h]x, C += m 1
        k = o_ib + 13 * i
        m = work[k]
        h0 = work[k + 1]
        h1 = work[k + 2]
        h2 = work[k + 3]
        A00 += work[k + 4]
        A01 += work[k + 5]
        A02 += work[k + 6]
        A11 += work[k + 7]
        A12 += work[k + 8]
        A22 += work[k + 9]
        B01 -= h2
        B02 += h1
        B10 += h2
        B12 -= h0
        B20 -= h1
        B21 += h0
        C00 += m
        C11 += m
        C22 += m
        k = o_p + 6 * i
        P0 += work[k]
        P1 += work[k + 1]
        P2 += work[k + 2]
        P3 += work[k + 3]
        P4 += work[k + 4]
        P5 += work[k + 5]
        k = o_s + 6 * i
        z0 = work[k]
        z1 = work[k + 1]
        z2 = work[k + 2]
        s0 = work[k + 3]
        s1 = work[k + 4]
        s2 = work[k + 5]
        # U = I^A S, D = S^T U + armature, u = tau - S^T p^A
        U0, U1, U2, U3, U4, U5 = _artic_apply(A00, A01, A02, A11, A12, A22, B00, B01, B02, B10, B11, B12,
                                              B20, B21, B22, C00, C01, C02, C11, C12, C22, z0, z1, z2, s0, s1, s2)
        D = (z0 * U0 + z1 * U1 + z2 * U2) + (s0 * U3 + s1 * U4 + s2 * U5) + armature[i]
        if not D > 0.0:   # not positive (e.g. a non-finite q): no acceleration to give
            for j in range(n):
                ddq_out[j] = np.nan
            return
        iD = 1.0 / D
        ui = tau[i] - ((z0 * P0 + z1 * P1 + z2 * P2) + (s0 * P3 + s1 * P4 + s2 * P5))
        k = o_u + 6 * i
        work[k] = U0
        work[k + 1] = U1
        work[k + 2] = U2
        work[k + 3] = U3
        work[k + 4] = U4
        work[k + 5] = U5
        work[o_d + i] = iD
        work[o_x + i] = ui
        if i > 0:
            # I^a = I^A - U D^-1 U^T, p^a = P + I^a c + U D^-1 u: the parent's share
            W0 = U0 * iD
            W1 = U1 * iD
            W2 = U2 * iD
            W3 = U3 * iD
            W4 = U4 * iD
            W5 = U5 * iD
            A00 -= U0 * W0
            A01 -= U0 * W1
            A02 -= U0 * W2
            A11 -= U1 * W1
            A12 -= U1 * W2
            A22 -= U2 * W2
            B00 -= U0 * W3
            B01 -= U0 * W4
            B02 -= U0 * W5
            B10 -= U1 * W3
            B11 -= U1 * W4
            B12 -= U1 * W5
            B20 -= U2 * W3
            B21 -= U2 * W4
            B22 -= U2 * W5
            C00 -= U3 * W3
            C01 -= U3 * W4
            C02 -= U3 * W5
            C11 -= U4 * W4
            C12 -= U4 * W5
            C22 -= U5 * W5
            k = o_c + 6 * i
            e0 = work[k]
            e1 = work[k + 1]
            e2 = work[k + 2]
            e3 = work[k + 3]
            e4 = work[k + 4]
            e5 = work[k + 5]
            ud = ui * iD
            g0, g1, g2, g3, g4, g5 = _artic_apply(A00, A01, A02, A11, A12, A22, B00, B01, B02, B10, B11, B12,
                                                  B20, B21, B22, C00, C01, C02, C11, C12, C22, e0, e1, e2, e3, e4, e5)
            P0 += g0 + U0 * ud
            P1 += g1 + U1 * ud
            P2 += g2 + U2 * ud
            P3 += g3 + U3 * ud
            P4 += g4 + U4 * ud
            P5 += g5 + U5 * ud
    # -- pass 3, outward, from the base acceleration -gravity
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    a3 = -gravity[0]
    a4 = -gravity[1]
    a5 = -gravity[2]
    for i in range(n):
        k = o_c + 6 * i
        a0 += work[k]
        a1 += work[k + 1]
        a2 += work[k + 2]
        a3 += work[k + 3]
        a4 += work[k + 4]
        a5 += work[k + 5]
        k = o_u + 6 * i
        qdd = (
            work[o_x + i]
            - ((work[k] * a0 + work[k + 1] * a1 + work[k + 2] * a2)
               + (work[k + 3] * a3 + work[k + 4] * a4 + work[k + 5] * a5))
        ) * work[o_d + i]
        ddq_out[i] = qdd
        k = o_s + 6 * i
        a0 += work[k] * qdd
        a1 += work[k + 1] * qdd
        a2 += work[k + 2] * qdd
        a3 += work[k + 3] * qdd
        a4 += work[k + 4] * qdd
        a5 += work[k + 5] * qdd


# ---------------------------------------------------------------------------
# Coriolis matrix
# ---------------------------------------------------------------------------


@njit(cache=True, fastmath=False)
def _dmass_core(n, dM, work):
    """dM[i, j, k] = dM_ij/dq_k, analytic, from S and the composite inertias."""
    _, _, o_s, _, o_ic, o_v, o_a, _, o_F, _, _, _, _ = _offsets(n)
    S = work[o_s : o_s + 6 * n].reshape((n, 6))
    Ic = work[o_ic : o_ic + 13 * n].reshape((n, 13))
    F = work[o_F : o_F + 6 * n].reshape((n, 6))
    # two 6-vector scratch buffers in the (here unused) velocity/acceleration blocks
    t1 = work[o_v : o_v + 6]
    t2 = work[o_a : o_a + 6]
    for i in range(n):
        for j in range(i, n):
            for k in range(n):
                if k <= i:
                    d = 0.0
                elif k <= j:
                    # i < k <= j: (S_i x S_k) . (Ic_j S_j)
                    d = _motion_cross_dot(S[i], S[k], F[j])
                else:
                    # k > j: (S_i x S_k) . (Ic_k S_j) + (S_j x S_k) . (Ic_k S_i)
                    _inertia_apply(Ic[k], S[j], t1)
                    _inertia_apply(Ic[k], S[i], t2)
                    d = _motion_cross_dot(S[i], S[k], t1) + _motion_cross_dot(S[j], S[k], t2)
                dM[i, j, k] = d
                dM[j, i, k] = d


@njit(cache=True, fastmath=False)
def mass_matrix_derivatives(R0, p0, axis, mass, com, inertia, q, dM_out, work):
    """Analytic partial derivatives dM_out[i, j, k] = ∂M_ij/∂q_k of the mass matrix of Eq (1).

    For a serial chain with motion subspaces S_i and composite inertias
    Ic_j (base frame), and i <= j: ∂M_ij/∂q_k = 0 for k <= i,
    (S_i × S_k)·(Ic_j S_j) for i < k <= j, and
    (S_i × S_k)·(Ic_k S_j) + (S_j × S_k)·(Ic_k S_i) for k > j.  The armature
    is constant and does not enter.
    """
    n = q.shape[0]
    _, _, _, _, _, _, _, _, _, o_m, _, _, _ = _offsets(n)
    Mw = work[o_m : o_m + n * n].reshape((n, n))
    _kinematics_and_inertias(R0, p0, axis, mass, com, inertia, q, work)
    _composite_core(n, Mw, work)
    _dmass_core(n, dM_out, work)


@njit(cache=True, fastmath=False)
def coriolis_matrix(R0, p0, axis, mass, com, inertia, q, dq, C_out, work):
    """Coriolis/centripetal matrix C(q, q̇) of Eq (1) from Christoffel symbols.

    C_ij = Σ_k ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) q̇_k with the analytic
    mass-matrix derivatives of :func:`mass_matrix_derivatives`; C q̇ equals the
    velocity terms of RNEA and Ṁ − 2C is skew-symmetric (the constant armature
    does not enter C).  Writes ``C_out`` (n, n).
    """
    n = q.shape[0]
    _, _, _, _, _, _, _, _, _, o_m, _, _, o_dm = _offsets(n)
    Mw = work[o_m : o_m + n * n].reshape((n, n))
    dM = work[o_dm : o_dm + n * n * n].reshape((n, n, n))
    _kinematics_and_inertias(R0, p0, axis, mass, com, inertia, q, work)
    _composite_core(n, Mw, work)
    _dmass_core(n, dM, work)
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += (dM[i, j, k] + dM[i, k, j] - dM[j, k, i]) * dq[k]
            C_out[i, j] = 0.5 * acc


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
