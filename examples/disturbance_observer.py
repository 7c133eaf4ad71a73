"""A nonlinear disturbance observer (Chen's NDOB) as a dftc observer component.

Each joint module models itself as M ddq + G(q) + F(q, dq) = u + d, with d everything its local
model lacks (the actuator fault and the coupling of the other joints). With the auxiliary state
z and d_hat = z + L M dq,

    dz/dt = -L d_hat - L (u - G(q) - F(q, dq))

gives d(d_hat)/dt = L (d - d_hat): the estimate follows d through a first-order lag of bandwidth
L, from the joint's own position, velocity and command alone (no acceleration, no torque
sensor). Euler-discretised at the module's sample period; L Ts < 1 keeps it stable.

Use it with ``dftc --plugin examples/disturbance_observer.py run my.toml`` and::

    [observer]
    level = "disturbance_observer"

    [components.disturbance_observer]
    bandwidth = 50.0
"""
from numba import njit

import dftc
from dftc.components.local_model import M_NOM, friction, gravity

BANDWIDTH = 0
Z = 0


@njit(cache=True, inline="always")
def estimate(p, x, w, s, m, b, Ts):
    """d_hat of this sample; the first sample starts z so that d_hat = 0."""
    lm = p[BANDWIDTH] * m[M_NOM]
    if x[Z] != x[Z]:
        x[Z] = -lm * s.dq
    return x[Z] + lm * s.dq


@njit(cache=True, inline="always")
def update(p, x, w, s, m, b, u, Ts):
    """Advance z over the period in which the command ``u`` is held."""
    L = p[BANDWIDTH]
    d_hat = x[Z] + L * m[M_NOM] * s.dq
    x[Z] += Ts * (-L * d_hat - L * (u - gravity(m, s.q) - friction(m, s.q, s.dq)))


COMPONENT = dftc.Component(
    name="disturbance_observer", kind="observer", step=estimate, update=update, states=("z",),
    initial={"z": float("nan")}, beside=("local",),
    params=(dftc.Param("bandwidth", 50.0, "L [1/s]: the estimate's first-order bandwidth (L Ts < 1)", lo=0.0,
                       hi=1e5, lo_open=True),),
    doc="nonlinear disturbance observer on the module's nominal local model (Chen 2000)")
COMPONENTS = [COMPONENT]
