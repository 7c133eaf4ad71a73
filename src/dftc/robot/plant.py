"""The plant of Eq (1) with friction, as one compiled interface over every model kind.

A plant enters the compiled loop as two arguments ``(cf_params, chain)``:
the closed-form 2-link arm passes ``chain = None``, a serial chain passes the
tuple ``(R0, p0, axis, mass, com, inertia, gravity, armature)`` (the ChainArrays
order). numba prunes the ``chain is None`` test at compile time, so each kind
gets its own machine code without a run-time branch. Both kinds carry their chain arrays, which give the
local split of Eq (2) for any model.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, types
from numba.extending import overload

from .chain import Chain, forward_dynamics, gravity_vector, mass_matrix, workspace_size
from .closed_form import config_a_chain, config_a_params, two_link_C, two_link_forward_dynamics
from .coriolis import mass_matrix_derivatives
from .config_b import config_b_chain
from .friction import plant_friction

CLOSED_FORM_2LINK = 0
CHAIN = 1


@dataclass(frozen=True)
class Plant:
    """A rigid-body model with its joint friction table (n, 7) (friction.py)."""

    name: str
    kind: int
    chain: Chain
    cf_params: np.ndarray
    friction: np.ndarray

    @property
    def n(self) -> int:
        return self.chain.n

    def compiled(self) -> tuple:
        """``(cf_params, chain)`` for ``accelerations``: chain is None for the closed-form kind."""
        if self.kind == CLOSED_FORM_2LINK:
            return (self.cf_params, None)
        a = self.chain.arrays()
        return (self.cf_params, (a.R0, a.p0, a.axis, a.mass, a.com, a.inertia, a.gravity, a.armature))

    def workspace(self) -> np.ndarray:
        """Work array for ``accelerations``: the chain kernels' workspace plus, in its last n entries,
        the net torque tau - F(q, dq) of the latest call (read back when a sample is recorded)."""
        return np.zeros(workspace_size(self.n) + self.n)

    def local_split(self) -> list[dict]:
        """The module-local terms of Eq (2) for every joint i: M_i and G_i(q_i) = a sin q_i + b cos q_i + c.

        M_i(q_i) and G_i(q_i) are M_ii(q) and G_i(q) with every other joint at its zero position;
        M_ii includes the joint's armature (M_ii + armature_i).
        In a serial chain of revolute joints M_ii does not depend on q_i, so M_i is a constant and
        C_i = 1/2 dM_i/dq_i dq_i = 0; rotating one joint moves its subtree's centre of mass on a
        circle, so G_i(q_i) is exactly a sinusoid plus a constant.
        """
        a = self.chain.arrays()
        n = self.n
        work = np.zeros(workspace_size(n))
        M = np.zeros((n, n))
        G = np.zeros(n)
        out = []
        for i in range(n):
            q = np.zeros(n)
            mass_matrix(a.R0, a.p0, a.axis, a.mass, a.com, a.inertia, a.armature, q, M, work)
            g_at = []
            for qi in (0.0, 0.5 * np.pi, np.pi):
                q[i] = qi
                gravity_vector(a.R0, a.p0, a.axis, a.mass, a.com, a.inertia, a.gravity, q, G, work)
                g_at.append(G[i])
            c = 0.5 * (g_at[0] + g_at[2])
            out.append({"M": float(M[i, i]), "grav_sin": float(g_at[1] - c),
                        "grav_cos": float(0.5 * (g_at[0] - g_at[2])), "grav_const": float(c)})
        return out


def local_array(split: list[dict]) -> np.ndarray:
    """Plant.local_split() as an (n, 4) array (M_i, grav_sin, grav_cos, grav_const) for the loop."""
    return np.array([[s["M"], s["grav_sin"], s["grav_cos"], s["grav_const"]] for s in split], dtype=np.float64)


def build_plant(model: str, friction: np.ndarray) -> Plant:
    """The named model of a scenario's [robot] table with its friction table."""
    if model == "config_a":
        return Plant(model, CLOSED_FORM_2LINK, config_a_chain(), config_a_params(), friction)
    if model == "config_a_chain":
        return Plant(model, CHAIN, config_a_chain(), config_a_params(), friction)
    if model == "config_b":
        return Plant(model, CHAIN, config_b_chain(), np.zeros(8), friction)
    raise ValueError(f"robot.model: unknown model {model!r}")


def forward(cf_params, chain, q, dq, net, ddq, work):
    """ddq = M^-1 net: the closed form where ``chain`` is None, else the chain's articulated-body
    algorithm. Compiled, the choice is made by the type of ``chain`` (so a chain held in a record
    works as well as one passed as an argument); this body serves the uncompiled engine."""
    if chain is None:
        two_link_forward_dynamics(cf_params, q, dq, net, ddq)
    else:
        forward_dynamics(chain[0], chain[1], chain[2], chain[3], chain[4], chain[5], chain[6], chain[7],
                         q, dq, net, ddq, work)


@overload(forward, inline="always")
def _forward(cf_params, chain, q, dq, net, ddq, work):
    if isinstance(chain, types.NoneType):
        def closed_form(cf_params, chain, q, dq, net, ddq, work):
            two_link_forward_dynamics(cf_params, q, dq, net, ddq)
        return closed_form

    def serial_chain(cf_params, chain, q, dq, net, ddq, work):
        forward_dynamics(chain[0], chain[1], chain[2], chain[3], chain[4], chain[5], chain[6], chain[7],
                         q, dq, net, ddq, work)
    return serial_chain


@njit(cache=True, inline="always")
def _rate_closed_form(cf_params, q, dq, C, out):
    two_link_C(cf_params, q, dq, C)
    for i in range(q.shape[0]):
        acc = 0.0
        for j in range(q.shape[0]):
            acc += (C[i, j] + C[j, i]) * dq[j]
        out[i] = acc


@njit(cache=True, inline="always")
def _rate_chain(chain, q, dq, work, out):
    n = q.shape[0]
    at = n * n + 70 * n       # workspace.py: dM, the last n^3 entries of the n^3 + n^2 + 70 n
    dM = work[at:at + n * n * n].reshape((n, n, n))
    mass_matrix_derivatives(chain[0], chain[1], chain[2], chain[3], chain[4], chain[5], q, dM, work)
    for i in range(n):
        acc = 0.0
        for j in range(n):
            for k in range(n):
                acc += dM[i, j, k] * dq[k] * dq[j]
        out[i] = acc


def mass_matrix_rate(cf_params, chain, q, dq, C, work, out):
    """out = dM/dt dq = (C + C^T) dq of Eq (1) (the constant armature does not enter): from the closed
    form's C where ``chain`` is None (``C`` (n, n) is work), else from the chain's analytic dM/dq_k in
    the dM block of ``work`` (a chain workspace). Compiled, the type of ``chain`` chooses (as ``forward``)."""
    if chain is None:
        _rate_closed_form(cf_params, q, dq, C, out)
    else:
        _rate_chain(chain, q, dq, work, out)


@overload(mass_matrix_rate, inline="always")
def _mass_matrix_rate(cf_params, chain, q, dq, C, work, out):
    if isinstance(chain, types.NoneType):
        return lambda cf_params, chain, q, dq, C, work, out: _rate_closed_form(cf_params, q, dq, C, out)
    return lambda cf_params, chain, q, dq, C, work, out: _rate_chain(chain, q, dq, work, out)


@njit(cache=True, inline="always")
def accelerations(cf_params, chain, work, friction, q, dq, tau, ddq):
    """ddq = M^-1 (tau - F(q, dq) - C dq - G), Eq (1); tau is the torque the actuators deliver.

    ``(cf_params, chain)`` is Plant.compiled(); ``chain is None`` selects the closed form.
    """
    n = q.shape[0]
    net = work[-n:]
    for i in range(n):
        net[i] = tau[i] - plant_friction(friction[i], q[i], dq[i])
    forward(cf_params, chain, q, dq, net, ddq, work[:-n])
