"""One joint module alone on a one-joint plant that is exactly its nominal local model.

With no coupling (Z_i = 0) the observer's injection carries only the fault, so the estimate must
be precise: this isolates the derivation of Eqs (8)-(26) and (34)-(55) from the coupling question.
``single_joint`` is also the plant of tests/test_adaptation_signs.py.
"""
import numpy as np
import pytest

from dftc.engine import layout as L
from dftc.io import scenario
from dftc.engine import sim
from dftc.engine.joint_module import JointModule
from dftc.components.local_model import friction, gravity

TS = 1e-4


def _module(**overrides):
    sc = scenario.shipped("paper_config_a")
    b = sim.build(sc)
    p = b.params[0].copy()
    for k, v in overrides.items():
        p[getattr(L, k)] = v
    return JointModule(p, b.networks, TS), p


def single_joint(jm, p, t_end, fault=0.0, onset=1.0, true_mass=None, extra=None):
    """Isolated joint: M ddq + G(q) + F(q, dq) + extra(q, dq, t) = u + f_a, RK4 with the torque held.

    G and F are the module's own nominal terms; ``true_mass`` (default M_i) and ``extra`` (a torque
    the module's model does not know) make the plant differ from it. Tracks 0.5 sin 2t from the
    initial state (0, 1). Returns per sample t, the tracking error, f_a, f_a_hat, g-hat_io, e_i2,
    and the module's final state row.
    """
    M = p[L.M_NOM] if true_mass is None else true_mass
    m = p[L.MODEL_START:L.MODEL_END]          # the module's nominal local model
    extra = extra or (lambda q_, dq_, t_: 0.0)
    q, dq = 0.0, 1.0
    jm.reset(q, dq)
    n = int(round(t_end / TS))
    out = np.zeros((n, 6))
    for k in range(n):
        t = k * TS
        qd, dqd, ddqd = 0.5 * np.sin(2 * t), np.cos(2 * t), -2 * np.sin(2 * t)
        u = jm.step(q, dq, qd, dqd, ddqd)
        fa = fault if t >= onset else 0.0

        def acc(q_, dq_, t_):
            return (u + fa - gravity(m, q_) - friction(m, q_, dq_) - extra(q_, dq_, t_)) / M

        k1 = (dq, acc(q, dq, t))
        k2 = (dq + 0.5 * TS * k1[1], acc(q + 0.5 * TS * k1[0], dq + 0.5 * TS * k1[1], t + 0.5 * TS))
        k3 = (dq + 0.5 * TS * k2[1], acc(q + 0.5 * TS * k2[0], dq + 0.5 * TS * k2[1], t + 0.5 * TS))
        k4 = (dq + TS * k3[1], acc(q + TS * k3[0], dq + TS * k3[1], t + TS))
        x = jm.state
        out[k] = (t, qd - q, fa, x[L.FA_HAT], x[L.G_HAT_O], x[L.E2])
        q += TS / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        dq += TS / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        if not abs(q) < 100.0:             # a law that ran away: keep what it did until here
            out = out[:k + 1]
            break
    keys = ("t", "e", "fa", "fa_hat", "g_hat_o", "e2")
    return {**{name: out[:, c] for c, name in enumerate(keys)}, "state": jm.state.copy()}


@pytest.mark.parametrize("phi", [0.0, 0.05])
def test_isolated_joint_estimates_its_fault_precisely(phi):
    jm, p = _module(PHI=phi)
    r = single_joint(jm, p, 2.0, fault=5.0)
    t, e, fa, fhat = r["t"], r["e"], r["fa"], r["fa_hat"]
    settled = t >= 1.2
    assert np.sqrt(np.mean((fhat[settled] - fa[settled]) ** 2)) < 0.05 * 5.0
    pre = (t > 0.2) & (t < 1.0)
    assert np.sqrt(np.mean(fhat[pre] ** 2)) < 0.02 * 5.0   # little false estimate before onset
    assert np.max(np.abs(e[t > 0.5])) < 1e-3


def test_compensation_removes_the_fault_from_the_tracking_error():
    """Without Eq (48)'s -f_hat term the velocity-loop switching alone has to reject the fault."""
    errs = {}
    for comp in (1.0, 0.0):
        jm, p = _module(PHI=0.05, COMPENSATE=comp)
        r = single_joint(jm, p, 1.6, fault=30.0)
        t, e = r["t"], r["e"]
        errs[comp] = np.max(np.abs(e[(t >= 1.0) & (t < 1.6)]))
    assert errs[1.0] < 0.3 * errs[0.0]


def test_observer_g_adaptation_moves_toward_the_true_input_gain():
    """Eq (22) with its derived sign (D4) drives g-hat_io to 1/M_true; the printed sign (eta_go < 0)
    drives it away, onto the upper projection bound 5 g_nom.

    Measured (true inertia 1.4 x nominal, paper gains, 1 s): derived |g-hat - 1/M| = 4e-4, printed 4.4,
    from an initial error of 0.30."""
    M_true = 1.4 * 0.9666
    g_true = 1.0 / M_true
    err = {}
    for sign in (1.0, -1.0):
        jm, p = _module(ETA_GO=sign * 5.0)
        r = single_joint(jm, p, 1.0, true_mass=M_true)
        err[sign] = abs(np.mean(r["g_hat_o"][-1000:]) - g_true)
    g_nom = 1.0 / p[L.M_NOM]
    assert err[1.0] < 0.01 * abs(g_nom - g_true)
    assert err[-1.0] > 5.0 * abs(g_nom - g_true)
    assert np.mean(r["g_hat_o"][-1000:]) == pytest.approx(5.0 * g_nom, rel=1e-3)
