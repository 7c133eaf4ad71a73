"""Rigid placements and composite rigid bodies, shared by the module assembly and the URDF import."""
from __future__ import annotations

import math

import numpy as np

from .chain import rpy_to_matrix

class Frame:
    """A rigid placement (R, p); ``rpy`` is kept verbatim while it is exact."""

    __slots__ = ("R", "p", "rpy")

    def __init__(self, R: np.ndarray, p: np.ndarray, rpy: np.ndarray | None) -> None:
        self.R = R
        self.p = p
        self.rpy = rpy

    @classmethod
    def identity(cls) -> "Frame":
        return cls(np.eye(3), np.zeros(3), np.zeros(3))

    @classmethod
    def from_origin(cls, xyz: np.ndarray, rpy: np.ndarray) -> "Frame":
        return cls(rpy_to_matrix(rpy), np.array(xyz, dtype=np.float64), np.array(rpy))

    def is_identity(self) -> bool:
        return (
            self.rpy is not None
            and not np.any(self.rpy)
            and not np.any(self.p)
        )

    def compose(self, other: "Frame") -> "Frame":
        """self * other (other expressed in self)."""
        if self.is_identity():
            return other
        if other.is_identity():
            return self
        rpy = None
        if self.rpy is not None and other.rpy is not None and not np.any(other.rpy):
            rpy = self.rpy
        elif self.rpy is not None and other.rpy is not None and not np.any(self.rpy):
            rpy = other.rpy
        return Frame(self.R @ other.R, self.p + self.R @ other.p, rpy)

    def rpy_angles(self) -> np.ndarray:
        return self.rpy if self.rpy is not None else matrix_to_rpy(self.R)


def matrix_to_rpy(R: np.ndarray) -> np.ndarray:
    """Roll-pitch-yaw with rpy_to_matrix(rpy) == R to rounding, also near gimbal lock.

    The pitch is well conditioned; the yaw is taken from the first column and
    the roll from the residual rotation Ry(p)^T Rz(y)^T R, so that the three
    angles reproduce R even where roll and yaw are individually ill defined.
    """
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    yaw = math.atan2(R[1, 0], R[0, 0]) if math.hypot(R[0, 0], R[1, 0]) > 1e-300 else 0.0
    partial = rpy_to_matrix((0.0, pitch, yaw))
    rest = partial.T @ R
    roll = math.atan2(rest[2, 1], rest[1, 1])
    rpy = np.array([roll, pitch, yaw])
    err = float(np.max(np.abs(rpy_to_matrix(rpy) - R)))
    if err > 1e-12:  # pragma: no cover - guards the arithmetic above
        raise ValueError(f"internal error: rotation to roll-pitch-yaw off by {err:.3g}")
    return rpy


class CompositeBody:
    """Mass, first moment and second moment about the body frame origin."""

    __slots__ = ("mass", "first", "second")

    def __init__(self) -> None:
        self.mass = 0.0
        self.first = np.zeros(3)  # m c
        self.second = np.zeros((3, 3))  # I_com + m (|c|^2 1 - c c^T), about the origin

    def add(self, mass: float, com: np.ndarray, inertia: np.ndarray, frame: Frame) -> None:
        """Add a rigid body given in ``frame`` (its pose in the body frame)."""
        if mass == 0.0 and not np.any(inertia):
            return
        c = frame.p + frame.R @ com
        Ic = frame.R @ inertia @ frame.R.T
        self.mass += mass
        self.first += mass * c
        self.second += Ic + mass * (float(c @ c) * np.eye(3) - np.outer(c, c))

    def com_and_inertia(self) -> tuple[np.ndarray, np.ndarray]:
        if self.mass > 0.0:
            c = self.first / self.mass
        else:
            c = np.zeros(3)
        Ic = self.second - self.mass * (float(c @ c) * np.eye(3) - np.outer(c, c))
        return c, 0.5 * (Ic + Ic.T)
