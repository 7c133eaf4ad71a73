"""Each adaptation sign that docs/derivation.md derives against the printed one, in closed loop.

One joint module drives a one-joint plant (tests/test_joint_module.py: single_joint) that its
model gets wrong in the way the law must learn. The law with the paper's printed sign is the
same module with that gain negated (eta -> -eta flips the sign of the adaptation): it must fail
visibly where the derived law works, by at least 5x, on the quantity the law is for. Eq (22) is
in tests/test_joint_module.py. For the controller's Eqs (53), (54), whose printed signs are the
derived ones, the flipped sign must fail. Measured values are in each docstring.

Gains are raised above the paper's where the paper's would take minutes to show anything; the
gentle regime (boundary layer 0.05, rho2 = 5, mu = 100, no eta_p) keeps the torque smooth.
"""
import numpy as np

from dftc.engine import layout as L

from test_joint_module import _module, single_joint
from test_method_observer import basis, wsum

GENTLE = dict(RHO2=5.0, PHI=0.05, MU=100.0, ETA_P=0.0)


def model_error(q, dq, t):
    """Friction and gravity torque the module's model lacks."""
    return 3.0 * dq + 4.0 * np.sin(q)


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


def _weights(r, which: int):
    """The final weight vector ``which`` (0..5: theta_fo, go, po, f, g, p) of the paper networks (25, 5, 5, 5)."""
    o = L.weight_offsets(25, 5, 5, 5)
    return r["state"][o[which]:o[which + 1]]


def measured(law: str, **values) -> None:
    """The figures docs/derivation.md quotes, printed by ``pytest -s tests/test_adaptation_signs.py``."""
    print(f"{law}: " + ", ".join(f"{k} = {v:.3g}" for k, v in values.items()))


def test_eq21_derived_sign_learns_the_model_error_printed_sign_runs_away():
    """D4, Eq (21): theta_fo' = +eta e_i2 sigma. Model error 3 dq + 4 sin q N m, no fault, 2.5 s, eta_fo = 3000.

    Measured over [1.5, 2.5] s: false fault estimate RMS 2.97 N m without adaptation, 0.55 derived;
    printed: the weights run away (|theta_fo| 1.3e8), the estimate error reaches 7e5 N m and the
    joint is lost (tracking error 16 rad)."""
    res = {}
    for eta in (0.0, 3000.0, -3000.0):
        jm, p = _module(ETA_FO=eta, **GENTLE)
        r = single_joint(jm, p, 2.5, extra=model_error)
        late = r["t"] >= r["t"][-1] - 1.0
        res[eta] = (_rms(r["fa_hat"][late] - r["fa"][late]), float(np.linalg.norm(_weights(r, 0))), r)
    measured("Eq 21", false_estimate_rms_without=res[0.0][0], derived=res[3000.0][0], printed=res[-3000.0][0],
             printed_weights=res[-3000.0][1])
    assert res[3000.0][0] < 0.4 * res[0.0][0]                 # the derived law takes over the model error
    assert res[-3000.0][0] > 5.0 * res[0.0][0]                # the printed one makes it worse than none
    assert res[-3000.0][1] > 100.0 * res[3000.0][1]           # by weights that grow without bound
    assert np.max(np.abs(res[3000.0][2]["e"][res[3000.0][2]["t"] > 0.5])) < 1e-3


def test_eq23_derived_sign_covers_a_disturbance_beyond_kappa2_printed_sign_cannot():
    """D4, Eq (23): theta_po' = +eta |e_i2| sigma. A disturbance 8 sin(20 t) N m the networks cannot learn,
    kappa2 = 5 below it, eta_po = 1e4, 2 s. The printed sign is projected at 0: no robust term at all.

    Measured over [1, 2] s: e_i2 RMS 1.1e-3 derived, 0.18 printed; fault estimate error 0.25 vs 4.2 N m."""
    res = {}
    for eta in (1e4, -1e4):
        jm, p = _module(ETA_PO=eta, KAPPA2=5.0, **GENTLE)
        r = single_joint(jm, p, 2.0, extra=lambda q, dq, t: 8.0 * np.sin(20.0 * t))
        late = r["t"] >= 1.0
        res[eta] = (_rms(r["e2"][late]), _rms(r["fa_hat"][late] - r["fa"][late]), _weights(r, 2))
    measured("Eq 23", e2_rms_derived=res[1e4][0], printed=res[-1e4][0])
    assert res[1e4][0] * 20.0 < res[-1e4][0]
    assert res[1e4][1] * 5.0 < res[-1e4][1]
    assert np.all(res[-1e4][2] == 0.0) and res[1e4][2][0] == 10.0   # printed: pinned at 0; derived: at PO_MAX


def test_eq55_derived_sign_bounds_the_robust_weight_printed_sign_destabilizes():
    """D14, Eq (55): theta_p' = +eta |s_iv| sigma above the dead zone, bounded by 20. Constant fault 30 N m
    from 0.5 s without compensation (the robust term must act), eta_p = 500, 2 s.

    Measured over [1.5, 2] s: tracking RMS 8.4e-7 rad derived, 5.2e-5 printed (1.7e-6 without the
    term); printed weights reach -390 and keep falling, derived stay within [0, 20]."""
    res = {}
    for eta in (500.0, -500.0):
        jm, p = _module(ETA_P=eta, RHO2=5.0, PHI=0.05, MU=100.0, COMPENSATE=0.0)
        r = single_joint(jm, p, 2.0, fault=30.0, onset=0.5)
        res[eta] = (_rms(r["e"][r["t"] >= 1.5]), _weights(r, 5))
    measured("Eq 55", tracking_rms_derived=res[500.0][0], printed=res[-500.0][0],
             printed_weight_min=float(np.min(res[-500.0][1])))
    assert res[500.0][0] * 20.0 < res[-500.0][0]
    assert np.all((res[500.0][1] >= 0.0) & (res[500.0][1] <= 20.0))
    assert np.min(res[-500.0][1]) < -100.0


def test_eq53_printed_sign_learns_flipped_sign_runs_away():
    """Eq (53) as printed (D13): theta_f' = -eta s_iv sigma. Model error 3 dq + 4 sin q N m, no compensation
    (so that the controller's network, not the estimate, has to take it), mu = 1, eta_f = 300, 2 s.

    Measured over [1, 2] s: tracking RMS 3.6e-6 rad printed, 1.5 rad flipped."""
    res = {}
    for eta in (300.0, -300.0):
        jm, p = _module(ETA_F=eta, COMPENSATE=0.0, **{**GENTLE, "MU": 1.0})
        r = single_joint(jm, p, 2.0, extra=model_error)
        res[eta] = _rms(r["e"][r["t"] >= 1.0])
    measured("Eq 53", tracking_rms_printed=res[300.0], flipped=res[-300.0])
    assert res[300.0] < 1e-4 and res[-300.0] > 0.1


def test_eq54_printed_sign_is_stable_flipped_sign_runs_to_the_bound():
    """Eq (54) as printed (D13) with the boundary layer: theta_g' = -eta s_iv sigma u_ic. True inertia
    1.4 x nominal, mu = 1, eta_g = 100, 1 s. With the estimate compensating, g-hat_i need not move: the
    printed law leaves it; the flipped one is positive feedback and drives it to its lower bound.

    Measured: g-hat_i at q = 0 stays 1.035 printed, 0.28 flipped; tracking RMS over [0.5, 1] s
    1.2e-8 vs 5.7e-5 rad."""
    res = {}
    for eta in (100.0, -100.0):
        jm, p = _module(ETA_G=eta, **{**GENTLE, "MU": 1.0})
        r = single_joint(jm, p, 1.0, true_mass=1.4 * p[L.M_NOM])
        g0 = p[L.G_NOM] + wsum(_weights(r, 4), basis(jm.networks.g, 0.0))
        res[eta] = (_rms(r["e"][r["t"] >= 0.5]), g0)
    g_nom = p[L.G_NOM]
    measured("Eq 54", g_hat_over_nominal_printed=res[100.0][1] / g_nom, flipped=res[-100.0][1] / g_nom,
             tracking_rms_printed=res[100.0][0], flipped_rms=res[-100.0][0])
    assert abs(res[100.0][1] - g_nom) < 0.01 * g_nom
    assert res[-100.0][1] < 0.4 * g_nom
    assert res[100.0][0] * 100.0 < res[-100.0][0]


def test_d5_estimate_without_delta_hat_loses_a_constant_fault():
    """D5, Eq (26): f_hat = g-hat^-1 (v_i2sigma + delta-hat). delta-hat (Eq 24) takes over the lasting part
    of the injection, so the printed g-hat^-1 v_i2sigma, recomputed here from the recorded e_i2 and
    g-hat_io, decays toward zero under a constant fault of 5 N m. In the linear part of Eq (25) the
    hand-over takes sigma / (kappa2 lambda) s: 1500 s at the paper's lambda = 1 (over [2, 3] s the two
    estimates then differ by 4 %: error RMS 0.0041 vs 0.0043 N m), 0.5 s at the lambda = 3000 used here.

    Measured over [2, 3] s: estimate error RMS 0.002 N m with delta-hat, 4.75 without."""
    jm, p = _module(PHI=0.05, LAMBDA=3000.0)
    r = single_joint(jm, p, 3.0, fault=5.0)
    late = r["t"] >= 2.0
    v2s = p[L.KAPPA2] * r["e2"] / (np.abs(r["e2"]) + p[L.SIGMA])           # Eq (25)
    printed = v2s / r["g_hat_o"]                                          # Eq (26) as printed
    err_d5 = _rms(r["fa_hat"][late] - r["fa"][late])
    err_printed = _rms(printed[late] - r["fa"][late])
    measured("D5", estimate_error_rms=err_d5, without_delta_hat=err_printed)
    assert err_d5 * 5.0 < err_printed
    assert err_d5 < 0.02 * 5.0
