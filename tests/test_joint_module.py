"""One joint module alone on a one-joint plant that is exactly its nominal local model.

With no coupling (Z_i = 0) the observer's injection carries only the fault, so the estimate must
be precise: this isolates the derivation of Eqs (8)-(26) and (34)-(55) from the coupling question.
"""
import numpy as np
import pytest

from dftc import layout as L
from dftc import scenario, sim
from dftc.joint import JointModule
from dftc.local_model import friction, gravity

TS = 1e-4


def _module(**overrides):
    sc = scenario.shipped("paper_config_a")
    b = sim.build(sc)
    p = b.params[0].copy()
    for k, v in overrides.items():
        p[getattr(L, k)] = v
    return JointModule(p, b.networks, TS), p


def _run(jm, p, fault, t_end, true_mass=None, onset=1.0):
    """Isolated joint: M ddq + G(q) + F(q, dq) = u + f_a, RK4 with the torque held."""
    M = p[L.M_NOM] if true_mass is None else true_mass
    ref = lambda t: (0.5 * np.sin(2 * t), np.cos(2 * t), -2 * np.sin(2 * t))
    q, dq = 0.0, 1.0
    jm.reset(q, dq)
    n = int(round(t_end / TS))
    out = np.zeros((n, 5))
    for k in range(n):
        t = k * TS
        qd, dqd, ddqd = ref(t)
        u = jm.step(q, dq, qd, dqd, ddqd)
        fa = fault if t >= onset else 0.0
        acc = lambda q_, dq_: (u + fa - gravity(p, q_) - friction(p, q_, dq_)) / M
        k1 = (dq, acc(q, dq))
        k2 = (dq + 0.5 * TS * k1[1], acc(q + 0.5 * TS * k1[0], dq + 0.5 * TS * k1[1]))
        k3 = (dq + 0.5 * TS * k2[1], acc(q + 0.5 * TS * k2[0], dq + 0.5 * TS * k2[1]))
        k4 = (dq + TS * k3[1], acc(q + TS * k3[0], dq + TS * k3[1]))
        out[k] = (t, qd - q, fa, jm.fault_estimate, jm.state[L.G_HAT_O])
        q += TS / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        dq += TS / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return out


@pytest.mark.parametrize("phi", [0.0, 0.05])
def test_isolated_joint_estimates_its_fault_precisely(phi):
    jm, p = _module(PHI=phi)
    out = _run(jm, p, fault=5.0, t_end=2.0)
    t, e, fa, fhat = out[:, 0], out[:, 1], out[:, 2], out[:, 3]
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
        out = _run(jm, p, fault=30.0, t_end=1.6)
        t, e = out[:, 0], out[:, 1]
        errs[comp] = np.max(np.abs(e[(t >= 1.0) & (t < 1.6)]))
    assert errs[1.0] < 0.3 * errs[0.0]


def test_observer_g_adaptation_moves_toward_the_true_input_gain():
    """Eq (22) with its derived sign drives g-hat_io toward 1/M_true; the printed sign drives it away."""
    M_true = 1.4 * 0.9666
    jm, p = _module(ETA_GO=5.0)
    out = _run(jm, p, fault=0.0, t_end=1.0, true_mass=M_true)
    g_end = np.mean(out[-1000:, 4])
    g_true, g_nom = 1.0 / M_true, 1.0 / p[L.M_NOM]
    assert abs(g_end - g_true) < 0.5 * abs(g_nom - g_true)
