"""The robust weight laws of docs/derivation.md D27: sigma-modification (``leakage``), e-modification
(``e_leakage``) and projection onto a norm ball (``weight_bound``), options of [observer] and
[controller] that are off (0) by default.

The drift case: one joint module on a one-joint plant that is its own nominal model, tracking
0.5 sin 2t for 16 s while its velocity sensor adds white noise (0.05 rad/s RMS, a fixed seed).
The paper's laws are run with their rates raised (eta_fo = 3000, eta_po = 300, eta_f = 300,
eta_p = 500) and without the bounds dftc adds to the printed Eqs (23), (55) (no box on theta_po,
theta_p, no dead zone), so that noise alone drives them. Measured values are in the docstrings
(``pytest -s`` prints them).
"""
import functools
import math

import numpy as np
import pytest

from dftc.components.local_model import friction, gravity
from dftc.engine import layout as L
from dftc.engine import sim
from dftc.io import scenario as S
from dftc.io.scenario import ScenarioError

from helpers import shortened
from test_joint_module import TS, _module

NETS = ("theta_fo", "theta_go", "theta_po", "theta_f", "theta_g", "theta_p")
SIZES = (25, 5, 5, 25, 5, 5)                     # the paper's networks (f, g, p_observer | f, g, p_controller)
PAPER_LAWS = dict(RHO2=5.0, PHI=0.05, MU=100.0, ETA_FO=3000.0, ETA_PO=300.0, PO_MAX=1e9, ETA_F=300.0,
                  ETA_P=500.0, P_DEADZONE=0.0, P_MAX=1e9)
T_END, NOISE = 16.0, 0.05
SIGMA_W, NU, M = 0.01, 1.0, 5.0
OPTIONS = {"paper": {}, "sigma": {"LEAKAGE_O": SIGMA_W, "LEAKAGE": SIGMA_W},
           "e_mod": {"E_LEAKAGE_O": NU, "E_LEAKAGE": NU}, "ball": {"WEIGHT_BOUND_O": M, "WEIGHT_BOUND": M}}


@functools.lru_cache(maxsize=None)
def noisy_run(option: str):
    """Per sample the norm of each of the six weight vectors; and sup |e_i2|, sup |s_iv|, the largest
    |weight| of each vector over the run and the tracking error's max after 0.5 s."""
    jm, p = _module(**PAPER_LAWS, **OPTIONS[option])
    m, mass = p[L.MODEL_START:L.MODEL_END], p[L.M_NOM]
    o = L.weight_offsets(*SIZES[:4])
    starts = np.array(o[:6]) - o[0]
    noise = np.random.default_rng(20150101).standard_normal(int(round(T_END / TS))) * NOISE
    q, dq = 0.0, 1.0
    jm.reset(q, dq)
    norms = np.zeros((noise.size, 6))
    wmax, e_sup, s_sup, err = np.zeros(6), 0.0, 0.0, 0.0
    for k in range(noise.size):
        t = k * TS
        qd, dqd, ddqd = 0.5 * math.sin(2 * t), math.cos(2 * t), -2 * math.sin(2 * t)
        u = jm.step(q, dq + noise[k], qd, dqd, ddqd)

        def acc(q_, dq_):
            return (u - gravity(m, q_) - friction(m, q_, dq_)) / mass

        k1 = (dq, acc(q, dq))
        k2 = (dq + 0.5 * TS * k1[1], acc(q + 0.5 * TS * k1[0], dq + 0.5 * TS * k1[1]))
        k3 = (dq + 0.5 * TS * k2[1], acc(q + 0.5 * TS * k2[0], dq + 0.5 * TS * k2[1]))
        k4 = (dq + TS * k3[1], acc(q + TS * k3[0], dq + TS * k3[1]))
        q += TS / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        dq += TS / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        x = jm.state
        w = x[o[0]:o[6]]
        norms[k] = np.sqrt(np.add.reduceat(w * w, starts))
        wmax = np.maximum(wmax, np.maximum.reduceat(np.abs(w), starts))
        e_sup, s_sup = max(e_sup, abs(x[L.E2])), max(s_sup, abs(x[L.S_V]))
        if t > 0.5:
            err = max(err, abs(qd - q))
    return norms, wmax, e_sup, s_sup, err


def _at(norms, frac):
    return norms[int(frac * (len(norms) - 1))]


def test_the_paper_laws_drift_under_sensor_noise():
    """||theta|| at 16 s over ||theta|| at 8 s, measured: theta_fo 1.45, theta_po 2.03, theta_f 2.34,
    theta_p 2.18, with norms 46.5, 203, 9.2, 478 at 16 s: the laws integrate the noise; theta_po and
    theta_p grow linearly, since |e| > 0 in every sample. (theta_go, theta_g, at the paper's rates
    0.02 and 0.001, stay near 0.1.)"""
    norms, err = noisy_run("paper")[0], noisy_run("paper")[4]
    half, end = _at(norms, 0.5), _at(norms, 1.0)
    ratio = dict(zip(NETS, end / half))
    print("paper laws, ||theta(16 s)|| / ||theta(8 s)||:", {k: round(float(v), 3) for k, v in ratio.items()},
          "final norms:", np.round(end, 3), "tracking max", f"{err:.3g}")
    assert ratio["theta_po"] > 1.8 and ratio["theta_p"] > 1.8 and ratio["theta_f"] > 1.8
    assert ratio["theta_fo"] > 1.3
    assert end[2] > 150.0 and end[5] > 400.0                     # far beyond what the robust laws keep


@pytest.mark.parametrize("option", ["sigma", "e_mod", "ball"])
def test_robust_laws_keep_the_weights_bounded(option):
    """Under the same noise, with each option in both the observer and the controller:

    * sigma-modification (sigma_w = 0.01): each f or p weight |theta_k| <= sup|e| / sigma_w (D27);
      measured largest norms over the run 0.71, 4.2, 0.20, 5.3 (theta_fo, theta_po, theta_f,
      theta_p) against 46.5, 203, 9.2, 478 of the paper's laws at 16 s;
    * e-modification (nu = 1): each f or p weight |theta_k| <= 1 / nu (D27); measured largest norms
      0.49, 1.05, 0.076, 1.25;
    * projection (M = 5): every weight vector ||theta|| <= M at every sample; theta_fo, theta_po,
      theta_p sit on the ball (5.0), theta_f stays inside it (4.1).

    The weights stop growing: the largest norm of the second half is below 1.5 x that of the first
    (measured at most 1.14 with sigma_w, 1.00 with nu, 1.00 on the ball), and the joint still tracks
    within 4.1e-4 rad (4.3e-4 with the paper's laws)."""
    norms, wmax, e_sup, s_sup, err = noisy_run(option)
    paper = noisy_run("paper")[0]
    n = len(norms)
    first, second = norms[: n // 2].max(axis=0), norms[n // 2:].max(axis=0)
    print(option, "largest norms:", np.round(norms.max(axis=0), 4), "second / first half:",
          np.round(second / np.maximum(first, 1e-300), 3), "sup|e2|", round(e_sup, 4), "sup|s_v|", round(s_sup, 4),
          "tracking max", f"{err:.3g}")
    drifting = [0, 2, 3, 5]                                      # theta_fo, theta_po, theta_f, theta_p
    held = [0, 2, 5] if option == "ball" else drifting           # theta_f stays inside the ball
    assert np.all(second[held] < 1.5 * first[held])
    if option != "ball":
        assert np.all(norms.max(axis=0)[drifting] < 0.1 * _at(paper, 1.0)[drifting])
    if option == "sigma":
        e_of = np.array([e_sup, e_sup, e_sup, s_sup, s_sup, s_sup])
        assert np.all(wmax[drifting] <= (e_of / SIGMA_W)[drifting] * (1 + 1e-12))
        assert norms.max() < 10.0
    elif option == "e_mod":
        assert np.all(wmax[drifting] <= (1.0 / NU) * (1 + 1e-12))
        assert norms.max() < 2.0
    else:
        assert norms.max() <= M * (1 + 1e-12)
        assert np.all(_at(paper, 1.0)[drifting] > 1.8 * M)
        assert np.all(second[[0, 2, 5]] > 0.99 * M)                # the ball, not the noise, bounds them
    assert err < 1e-3                                             # and the joint still tracks


@functools.lru_cache(maxsize=None)
def _scenario_run(**changes):
    sc = shortened(S.shipped("paper_config_a"), 0.3, onset=0.15).replace(changes)
    tr = sim.simulate(sc)
    assert tr.completed, tr.message
    return tr


@pytest.mark.parametrize("field, value", [("observer.leakage", 0.1), ("observer.e_leakage", 10.0),
                                          ("observer.weight_bound", 1e-3), ("controller.leakage", 0.1),
                                          ("controller.e_leakage", 10.0), ("controller.weight_bound", 0.05)])
def test_each_option_reaches_the_compiled_step_and_changes_the_run(field, value):
    """Configuration A, 0.3 s, fault at 0.15 s: the field lands in its column of every module's row
    and the recorded run differs from the paper's laws (the default run is the paper's, bit for bit:
    tests/test_realism_seeds.py, tests/test_engine_reference.py)."""
    col = {"observer.leakage": L.LEAKAGE_O, "observer.e_leakage": L.E_LEAKAGE_O,
           "observer.weight_bound": L.WEIGHT_BOUND_O, "controller.leakage": L.LEAKAGE,
           "controller.e_leakage": L.E_LEAKAGE, "controller.weight_bound": L.WEIGHT_BOUND}[field]
    sc = shortened(S.shipped("paper_config_a"), 0.3, onset=0.15)
    assert np.all(sim.build(sc).params[:, col] == 0.0)
    assert np.all(sim.build(sc.replace({field: value})).params[:, col] == value)
    base, tr = _scenario_run(), _scenario_run(**{field: value})
    watched = ("f_a_hat", "e2", "delta_hat") if field.startswith("observer") else ("u", "s_v", "q")
    diff = max(float(np.max(np.abs(tr.signals[k] - base.signals[k]))) for k in watched)
    print(field, value, "largest change of", watched, f"{diff:.3g}")
    assert diff > 1e-9
    assert np.all(np.isfinite(tr.signals["u"]))


@pytest.mark.parametrize("field", ["observer.leakage", "observer.e_leakage", "observer.weight_bound",
                                   "controller.leakage", "controller.e_leakage", "controller.weight_bound"])
def test_a_negative_value_is_refused_naming_the_field(field):
    raw = S.shipped("paper_config_a").to_dict()
    table, key = field.split(".")
    raw[table][key] = -1.0
    with pytest.raises(ScenarioError) as err:
        S.from_dict(raw)
    assert str(err.value) == f"{field}: must be >= 0, got -1"
