"""One sample of the dual closed-loop controller (Eqs 34-55) against values computed by hand.

The expected values are written out below in plain Python from the printed equations and the
deviations of docs/derivation.md: the position loop with the derived law of Eq (39) (D11), its
analytic derivative (D12), the torque of Eq (48) with the boundary layer of D15, the adaptation
laws (53)-(55) with the derived sign of Eq (55), its dead zone and bound (D14), the sampled
regressor of Eq (54) (D13) and the projection of g-hat (D9). One full DFTC sample is then
checked column by column: the fault estimate of the observer (hand values of
tests/test_method_observer.py) enters the torque, and the observer propagates with that torque.
"""
import math

import numpy as np
import pytest

from dftc.engine import layout as L
from dftc.engine.joint_module import JointModule

from test_method_observer import (SIGNALS, TS, basis, compare, g_adaptation, nominal_f, observer_by_hand,
                                  param_row, projected_g, sgn, small_networks, state_row, weight_slices, wsum)


def switching(s: float, phi: float) -> float:
    """D15: sgn(s_iv) as printed for phi = 0, else sat(s_iv / phi)."""
    return sgn(s) if phi == 0.0 else min(max(s / phi, -1.0), 1.0)


def controller_by_hand(p, x, nw, q, dq, qd, dqd, ddqd, fa_hat, ts: float = TS) -> dict:
    """Torque u_i of Eq (48) and the controller's next state."""
    w = weight_slices(nw)
    k1, k2, rho1 = p[L.K1], p[L.K2], p[L.RHO1]
    e_p = qd - q                                            # Eq (34)
    s_p = e_p + k1 * x[L.INT_EP]                            # Eq (35), the integral up to this sample
    w_d = dqd + k1 * e_p + rho1 * s_p                       # Eq (39) without its circular e_iv (D11)
    e_v = w_d - dq                                          # Eq (37)
    s_v = e_v + k2 * x[L.INT_EV]                            # Eq (40)
    dw_d = ddqd + k1 * (dqd - dq) + rho1 * (dqd - dq + k1 * e_p)   # d/dt of Eq (39) from Eqs (34)-(36) (D12)
    sig_f = basis(nw.f, q, dq)                              # Eq (42)'s sigma_if(q_i, dq_i)
    sig_g = basis(nw.g, q)                                  # Eq (43)'s sigma_ig(q_i)
    sig_p = basis(nw.p_ctrl, abs(s_v))                      # Eq (49)'s sigma_ip(|s_iv|)
    f_hat = nominal_f(p, q, dq) + wsum(x[w["th_f"]], sig_f)          # Eq (42) on f_i^nom (D8)
    g_raw = 1.0 / p[L.M_NOM] + wsum(x[w["th_g"]], sig_g)              # Eq (43) on g_i^nom (D8)
    g_hat = projected_g(p, g_raw)                                     # D9
    v = -sgn(s_v) * wsum(x[w["th_p"]], sig_p)                         # Eq (49)
    # Eq (48): the bracket over g-hat is u_ic, the torque before fault compensation (D13)
    u_c = (-f_hat - v + dw_d + k2 * e_v + p[L.MU] * s_v + p[L.RHO2] * switching(s_v, p[L.PHI])) / g_hat
    u = u_c - p[L.COMPENSATE] * fa_hat                                # Eq (48), the -f-hat_ia term
    u = min(max(u, -p[L.U_MAX]), p[L.U_MAX])                          # the module's torque limit
    excess = max(abs(s_v) - p[L.P_DEADZONE], 0.0)                     # D14 dead zone
    th_p = [float(a) for a in x[w["th_p"]]]
    if excess > 0.0:
        # Eq (55) with the derived sign (D14), each weight bounded by P_MAX
        th_p = [min(a + ts * p[L.ETA_P] * excess * s, p[L.P_MAX]) for a, s in zip(th_p, sig_p)]
    return {
        "U": u, "UC": u_c, "S_P": s_p, "S_V": s_v,
        "INT_EP": x[L.INT_EP] + ts * e_p,                   # the integral of Eq (35), rectangle rule
        "INT_EV": x[L.INT_EV] + ts * e_v,                   # the integral of Eq (40)
        "th_f": [float(a) - ts * p[L.ETA_F] * s_v * s for a, s in zip(x[w["th_f"]], sig_f)],   # Eq (53)
        # Eq (54), printed sign, regressor u_ic of the previous sample (D13), projection (D9)
        "th_g": g_adaptation(p, x[w["th_g"]], sig_g, -p[L.ETA_G] * s_v * x[L.UC], g_raw, ts),
        "th_p": th_p,
    }


def dftc_step_by_hand(p, x, nw, signals=SIGNALS, ts: float = TS) -> dict:
    """One DFTC sample: estimate (Eq 26) -> torque (Eq 48) -> observer step with that torque (Eq 8)."""
    q, dq = signals["q"], signals["dq"]
    fa_hat = observer_by_hand(p, x, nw, q, dq, 0.0, ts)["FA_HAT"]     # Eq (26) reads the state only
    ctrl = controller_by_hand(p, x, nw, q, dq, signals["qd"], signals["dqd"], signals["ddqd"], fa_hat, ts)
    return {**ctrl, **observer_by_hand(p, x, nw, q, dq, ctrl["U"], ts)}


def run_step(p, x0, nw, signals=SIGNALS):
    jm = JointModule(p, nw, TS)
    jm.state[:] = x0
    u = jm.step(*signals.values())
    return jm, u


CASES = {   # (parameter changes, state changes); s_iv = 0.3408 unless the state says otherwise
    "boundary_layer_saturated": ({}, {}),
    "boundary_layer_linear": ({"PHI": 1.0}, {}),
    "hard_sgn_as_printed": ({"PHI": 0.0}, {}),
    "negative_s_v": ({}, {"INT_EV": -0.02}),
    "no_compensation": ({"COMPENSATE": 0.0}, {}),
    "no_nominal_model": ({"USE_NOMINAL": 0.0}, {}),
    "inside_the_dead_zone": ({"P_DEADZONE": 0.5}, {}),
    "theta_p_at_its_bound": ({"P_MAX": 3.0}, {"th_p": 2.99}),
    "torque_limited": ({"U_MAX": 2.0}, {}),
    "g_network_off_the_f_axis": ({}, {}),
}


@pytest.mark.parametrize("case", CASES)
def test_dftc_sample_equals_the_paper_by_hand(case):
    """Torque, fault estimate and every state column of one DFTC sample (observer + controller)."""
    nw = small_networks(g_on_f_axis=case != "g_network_off_the_f_axis")
    pc, xc = CASES[case]
    p, x0 = param_row(**pc), state_row(nw, **xc)
    jm, u = run_step(p, x0, nw)
    want = dftc_step_by_hand(p, x0, nw)
    np.testing.assert_allclose(u, want["U"], rtol=1e-12)
    np.testing.assert_allclose(jm.fault_estimate, want["FA_HAT"], rtol=1e-12)
    compare(jm.state, x0, nw, want, untouched=("MO_INT", "PID_INT"))
    if case == "torque_limited":
        assert u == 2.0 and want["UC"] - want["FA_HAT"] > 2.0
    if case == "inside_the_dead_zone":
        th = weight_slices(nw)["th_p"]
        assert np.array_equal(jm.state[th], x0[th])
    if case == "theta_p_at_its_bound":
        assert np.all(jm.state[weight_slices(nw)["th_p"]] == 3.0)


@pytest.mark.parametrize("where, x_g, eta_sign, moves", [
    ("below_the_band_pushed_further_down", -1.2, 1.0, False),   # s_iv, u_ic > 0: eta_g > 0 lowers g-hat
    ("below_the_band_pushed_back_in", -1.2, -1.0, True),
    ("above_the_band_pushed_further_up", 4.0, -1.0, False),
    ("above_the_band_pushed_back_in", 4.0, 1.0, True),
])
def test_controller_g_projection(where, x_g, eta_sign, moves):
    """D9: g-hat_i is clipped to its band in Eq (48), and a step of Eq (54) that pushes it further out is skipped."""
    nw = small_networks()
    p, x0 = param_row(ETA_G=eta_sign * 35.0), state_row(nw, th_g=x_g)
    jm, _ = run_step(p, x0, nw)
    want = dftc_step_by_hand(p, x0, nw)
    compare(jm.state, x0, nw, want)
    th = weight_slices(nw)["th_g"]
    assert (not np.array_equal(jm.state[th], x0[th])) == moves


def test_same_sample_at_the_paper_gains_and_period():
    """The paper's gains (hard sgn, Ts = 1e-4) on the shipped configuration A row: the hand values hold there too."""
    from dftc.io import scenario
    from dftc.engine import sim
    b = sim.build(scenario.shipped("paper_config_a"))
    nw = b.networks
    p = b.params[0]
    x0 = state_row(nw)
    jm = JointModule(p, nw, 1e-4)
    jm.state[:] = x0
    u = jm.step(*SIGNALS.values())
    want = dftc_step_by_hand(p, x0, nw, ts=1e-4)
    np.testing.assert_allclose(u, want["U"], rtol=1e-12)
    for name in ("X1_HAT", "X2_HAT", "DELTA_HAT", "FA_HAT", "S_V", "UC"):
        np.testing.assert_allclose(jm.state[getattr(L, name)], want[name], rtol=1e-12, err_msg=name)
    assert math.isfinite(u)
