"""A super-twisting sliding-mode controller as a dftc component (Levant's second-order sliding mode).

Each joint module runs, on its own signals only:

    s = de + lambda e,                       e = q_d - q
    u = M (ddq_d + lambda de) + G(q) + F(q, dq)  + M (alpha |s|^(1/2) sgn s + v) - c f_hat
    dv/dt = beta sgn s

with M, G, F the module's nominal local model and f_hat the module's fault estimate (whichever
observer the scenario selects; c = 1 compensates it, c = 0 ignores it). The continuous
super-twisting term rejects a bounded, Lipschitz disturbance without the chattering of a plain
sgn, for alpha, beta large enough against its bound.

Use it with ``dftc --plugin examples/super_twisting.py run my.toml`` and, in the scenario::

    [controller]
    kind = "super_twisting"

    [components.super_twisting]
    alpha = 30.0
"""
import numpy as np
from numba import njit

import dftc
from dftc.components.local_model import M_NOM, friction, gravity

LAMBDA, ALPHA, BETA, COMPENSATE = 0, 1, 2, 3     # columns of the parameter row, in declared order
V = 0                                            # the state: the integral term v


@njit(cache=True, inline="always")
def step(p, x, w, s, m, b, Ts):
    """u of this sample; ``p`` and ``x`` are this component's own parameter row and state."""
    e = s.qd - s.q
    de = s.dqd - s.dq
    sv = de + p[LAMBDA] * e
    sign = np.sign(sv)
    u = (m[M_NOM] * (s.ddqd + p[LAMBDA] * de + p[ALPHA] * np.sqrt(abs(sv)) * sign + x[V])
         + gravity(m, s.q) + friction(m, s.q, s.dq) - p[COMPENSATE] * s.fa_hat)
    x[V] += Ts * p[BETA] * sign
    return u


COMPONENT = dftc.Component(
    name="super_twisting", kind="controller", step=step, states=("v",),
    params=(
        dftc.Param("lambda", 20.0, "lambda [1/s] of the sliding variable s = de + lambda e", lo=0.0, hi=1e5,
                   lo_open=True),
        dftc.Param("alpha", 30.0, "alpha [rad^(1/2)/s^(3/2)]: the square-root term, per unit of M_i", lo=0.0, hi=1e6),
        dftc.Param("beta", 200.0, "beta [rad/s^3]: the integral term's rate, per unit of M_i", lo=0.0, hi=1e8),
        dftc.Param("compensate", True, "subtract the module's fault estimate", type="boolean"),
    ),
    doc="super-twisting sliding-mode control on the nominal local model, with fault compensation")
COMPONENTS = [COMPONENT]
