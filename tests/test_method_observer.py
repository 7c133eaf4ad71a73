"""One sample of the DSMO (Eqs 8-26) against values computed by hand from the paper.

The expected values are written out below in plain Python from the printed equations and the
deviations of docs/derivation.md (D3-D10), not from the implementation: Gaussian bases of the
RBF definition, the injections of Eqs (9), (17), (25), the estimate of Eq (26) with delta-hat
(D5), the forward-Euler step of Eq (8) with v_i2sigma in it (D6), the adaptation laws (21)-(24)
with their derived signs (D4), the sampled regressor of Eq (22) (D10) and the projections (D9).
Every state column the observer writes is compared, as are the columns it must leave alone.

Here the module runs the centralized computed-torque command (``u_given``), so the torque is an
input and only the observer is under test; tests/test_method_controller.py checks the
controller, and one DFTC sample with both, on the same hand values.
"""
import math

import numpy as np
import pytest

from dftc.engine import layout as L
from dftc.engine.joint_module import JointModule
from dftc.engine.networks import Networks
from dftc.components.rbf import RBFLayout

TS = 1e-3        # a longer period than the paper's, so that every increment is well above rounding


def small_networks(g_on_f_axis: bool = True) -> Networks:
    """f: 2 x 3 grid over (q, dq); g: 2 nodes (f's q axis) or 3 elsewhere; p: 3 and 2 nodes."""
    f = RBFLayout.grid([(-1.0, 1.0, 2), (-2.0, 2.0, 3)])
    g = RBFLayout.grid([(-1.0, 1.0, 2)]) if g_on_f_axis else RBFLayout.grid([(-1.2, 0.8, 3)], 1.3)
    return Networks(f=f, g=g, p_obs=RBFLayout.grid([(0.0, 0.1, 3)]), p_ctrl=RBFLayout.grid([(0.0, 1.0, 2)]))


def param_row(**changes) -> np.ndarray:
    """A joint module's parameters, every gain distinct and far from the paper's (so that a swap shows)."""
    p = np.zeros(L.N_PARAMS)
    values = dict(KAPPA1=7.0, KAPPA2=23.0, SIGMA=0.03, ETA_FO=70.0, ETA_GO=40.0, ETA_PO=250.0, LAMBDA=17.0,
                  PO_MAX=10.0, K1=0.3, K2=40.0, RHO1=6.0, RHO2=4.0, MU=2.5, ETA_F=90.0, ETA_G=35.0, ETA_P=300.0,
                  PHI=0.2, P_DEADZONE=0.01, P_MAX=20.0, G_LO=0.2, G_HI=5.0, COMPENSATE=1.0, USE_NOMINAL=1.0,
                  M_NOM=0.8, GRAV_SIN=-12.0, GRAV_COS=1.5, GRAV_CONST=0.4, FV=1.1, FC=0.7, FP_AMP=3.0,
                  FP_FREQ=2.0, FVC=0.3, U_MAX=math.inf, OBS_LEVEL=L.OBS_LOCAL, OBS_BW=300.0,
                  CTRL_KIND=L.CTRL_DFTC)
    values.update(changes)
    values["G_NOM"] = 1.0 / values["M_NOM"]
    for name, v in values.items():
        p[getattr(L, name)] = v
    return p


def weight_slices(nw: Networks) -> dict:
    """Where each weight vector sits in the state row (layout.weight_offsets)."""
    o = L.weight_offsets(nw.f.size, nw.g.size, nw.p_obs.size, nw.p_ctrl.size)
    sizes = (nw.f.size, nw.g.size, nw.p_obs.size, nw.f.size, nw.g.size, nw.p_ctrl.size)
    names = ("th_fo", "th_go", "th_po", "th_f", "th_g", "th_p")
    return {n: slice(o[k], o[k] + sizes[k]) for k, n in enumerate(names)}


def state_row(nw: Networks, **changes) -> np.ndarray:
    """A state in mid-run: every weight, integral and delta-hat nonzero; previous u and u_c held."""
    x = np.zeros(nw.state_width)
    x[L.X1_HAT], x[L.X2_HAT], x[L.DELTA_HAT] = 0.3655, -0.862, 0.9
    x[L.INT_EP], x[L.INT_EV], x[L.U], x[L.UC] = 0.021, -0.0043, 3.1, 2.4
    x[L.FA_HAT], x[L.G_HAT_O], x[L.S_P], x[L.S_V], x[L.E2] = 11.0, 12.0, 13.0, 14.0, 15.0  # overwritten
    x[L.MO_INT], x[L.PID_INT] = 0.77, -0.55                                                  # never read
    w = weight_slices(nw)
    rng = np.random.default_rng(7)
    for name in ("th_fo", "th_go", "th_f", "th_g"):
        x[w[name]] = rng.uniform(-0.4, 0.4, w[name].stop - w[name].start)
    x[w["th_po"]] = rng.uniform(0.5, 3.0, nw.p_obs.size)
    x[w["th_p"]] = rng.uniform(0.5, 3.0, nw.p_ctrl.size)
    for k, v in changes.items():
        x[w[k] if k in w else getattr(L, k)] = v
    return x


SIGNALS = dict(q=0.37, dq=-0.81, qd=0.42, dqd=-0.65, ddqd=1.3)


# ----------------------------------------------------------------------------- by hand, from the paper

def basis(layout: RBFLayout, *inputs) -> list[float]:
    """Gaussian RBF: sigma_k(x) = exp(-sum_d (x_d - c_kd)^2 / (2 b_d^2)), the sigma of Eqs (11)-(17)."""
    return [math.exp(-sum((x - c[d]) ** 2 / (2.0 * layout.widths[d] ** 2) for d, x in enumerate(inputs)))
            for c in layout.centres]


def wsum(weights, sig) -> float:
    """An RBF network's output theta^T sigma."""
    return sum(float(a) * b for a, b in zip(weights, sig))


def sgn(v: float) -> float:
    v = float(v)
    return float((v > 0) - (v < 0))


def nominal_f(p, q, dq) -> float:
    """f_i^nom of Eq (5) with the module's local model (D2, D8): -(G_i(q_i) + F_i(q_i, dq_i)) / M_i, C_i = 0."""
    if p[L.USE_NOMINAL] == 0.0:
        return 0.0                                                           # D8: the networks alone
    G = p[L.GRAV_SIN] * math.sin(q) + p[L.GRAV_COS] * math.cos(q) + p[L.GRAV_CONST]      # D2
    coul = math.tanh(dq / p[L.FVC]) if p[L.FVC] > 0 else sgn(dq)                         # D3
    F = p[L.FV] * dq + p[L.FP_AMP] * math.sin(p[L.FP_FREQ] * q) + p[L.FC] * coul         # Eq (63)
    return -(G + F) / p[L.M_NOM]


def projected_g(p, g_raw: float) -> float:
    """D9: g-hat kept in [G_LO, G_HI] x g_i^nom, g_i^nom = 1 / M_i (Eq 5)."""
    g_nom = 1.0 / p[L.M_NOM]
    return min(max(g_raw, p[L.G_LO] * g_nom), p[L.G_HI] * g_nom)


def g_adaptation(p, weights, sig, rate: float, g_raw: float, ts: float = TS) -> list[float]:
    """theta' = theta + Ts rate sigma, skipped when it would push g-hat further out of its band (D9)."""
    new = [float(w) + ts * rate * s for w, s in zip(weights, sig)]
    change = wsum(new, sig) - wsum(weights, sig)          # how g-hat would move
    g_nom = 1.0 / p[L.M_NOM]
    if (g_raw <= p[L.G_LO] * g_nom and change < 0) or (g_raw >= p[L.G_HI] * g_nom and change > 0):
        return [float(w) for w in weights]
    return new


def observer_by_hand(p, x, nw: Networks, q, dq, u, ts: float = TS) -> dict:
    """The DSMO's estimate and its next state after one period with torque ``u`` held (Eqs 8-26)."""
    w = weight_slices(nw)
    sig_f = basis(nw.f, q, dq)                  # Eq (13) at the measured q_i, dq_i (D7)
    sig_g = basis(nw.g, q)                      # Eq (14), D7
    e1 = q - x[L.X1_HAT]                        # e_i1 = x_i1 - x-hat_i1 (after Eq 9)
    e2 = dq - x[L.X2_HAT]                       # e_i2 = x_i2 - x-hat_i2
    sig_po = basis(nw.p_obs, abs(e2))           # Eq (17): sigma_ipo(|e_i2|)
    v1 = p[L.KAPPA1] * sgn(e1)                  # Eq (9), j = 1
    v2s = p[L.KAPPA2] * e2 / (abs(e2) + p[L.SIGMA])                 # Eq (25)
    g_raw = 1.0 / p[L.M_NOM] + wsum(x[w["th_go"]], sig_g)            # Eq (14) on g_i^nom (D8)
    g_o = projected_g(p, g_raw)                                      # D9
    fa_hat = (v2s + x[L.DELTA_HAT]) / g_o                            # Eq (26) with delta-hat (D5)
    f_o = nominal_f(p, q, dq) + wsum(x[w["th_fo"]], sig_f)           # Eq (13) on f_i^nom (D8)
    v = sgn(e2) * wsum(x[w["th_po"]], sig_po)                        # Eq (17)
    out = {
        "FA_HAT": fa_hat, "G_HAT_O": g_o, "E2": e2,
        "X1_HAT": x[L.X1_HAT] + ts * (x[L.X2_HAT] + v1),             # Eq (8), first row, forward Euler
        # Eq (8), second row, with v_i2sigma in place of v_i2 (D6); delta-hat of this sample
        "X2_HAT": x[L.X2_HAT] + ts * (f_o + g_o * u + v + v2s + x[L.DELTA_HAT]),
        "DELTA_HAT": x[L.DELTA_HAT] + ts * p[L.LAMBDA] * e2,          # Eq (24), as printed
        # Eq (21) with the derived sign (D4): theta_fo' = +eta_fo e_i2 sigma_f
        "th_fo": [float(a) + ts * p[L.ETA_FO] * e2 * s for a, s in zip(x[w["th_fo"]], sig_f)],
        # Eq (22), derived sign (D4); the regressor is the torque held over the last period (D10)
        "th_go": g_adaptation(p, x[w["th_go"]], sig_g, p[L.ETA_GO] * e2 * x[L.U], g_raw, ts),
        # Eq (23), derived sign (D4), projected onto [0, PO_MAX] (D9)
        "th_po": [min(max(float(a) + ts * p[L.ETA_PO] * abs(e2) * s, 0.0), p[L.PO_MAX])
                  for a, s in zip(x[w["th_po"]], sig_po)],
    }
    return out


# ----------------------------------------------------------------------------- the comparison

def compare(x_new, x_old, nw, expected: dict, untouched=()):
    """Every expected column to 1e-12 relative; for the weights, the increment too (1e-9 relative)."""
    w = weight_slices(nw)
    for name, want in expected.items():
        col = w[name] if name in w else getattr(L, name)
        got = x_new[col]
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-14, err_msg=name)
        inc_got, inc_want = got - x_old[col], np.asarray(want) - x_old[col]
        np.testing.assert_allclose(inc_got, inc_want, rtol=1e-9, atol=1e-15, err_msg=f"{name} increment")
    for name in untouched:
        col = w[name] if name in w else getattr(L, name)
        assert np.array_equal(x_new[col], x_old[col]), name


def observer_step(p, x0, nw, u_given, signals=SIGNALS):
    """One joint_step with the torque given (computed-torque kind): (module, returned u)."""
    p = p.copy()
    p[L.CTRL_KIND] = L.CTRL_COMPUTED_TORQUE
    jm = JointModule(p, nw, TS)
    jm.state[:] = x0
    u = jm.step(signals["q"], signals["dq"], signals["qd"], signals["dqd"], signals["ddqd"], u_given=u_given)
    return jm, u


CONTROLLER_COLUMNS = ("INT_EP", "INT_EV", "S_P", "S_V", "UC", "MO_INT", "PID_INT", "th_f", "th_g", "th_p")

CASES = {
    "generic": ({}, {}),
    "g_network_off_the_f_axis": ({}, {}),
    "no_nominal_model": ({"USE_NOMINAL": 0.0}, {}),
    "sgn_coulomb": ({"FVC": 0.0}, {}),
    "negative_e1_e2": ({}, {"X1_HAT": 0.41, "X2_HAT": -0.74}),
    "e2_beyond_the_boundary_layer": ({"SIGMA": 0.001}, {"X2_HAT": -0.6}),
    "theta_po_at_its_upper_bound": ({"PO_MAX": 1.0}, {"th_po": 0.995}),
    "theta_po_at_zero": ({"ETA_PO": -2500.0}, {"th_po": 0.01}),
}


@pytest.mark.parametrize("case", CASES)
def test_observer_sample_equals_the_paper_by_hand(case):
    """Estimate, both observer states, delta-hat and all three observer weight vectors after one sample."""
    nw = small_networks(g_on_f_axis=case != "g_network_off_the_f_axis")
    pc, xc = CASES[case]
    p, x0 = param_row(**pc), state_row(nw, **xc)
    jm, u = observer_step(p, x0, nw, u_given=-2.7)
    assert u == -2.7
    want = observer_by_hand(p, x0, nw, SIGNALS["q"], SIGNALS["dq"], u=-2.7)
    np.testing.assert_allclose(jm.fault_estimate, want["FA_HAT"], rtol=1e-12)
    compare(jm.state, x0, nw, {**want, "U": -2.7}, untouched=CONTROLLER_COLUMNS)
    bound = {"theta_po_at_its_upper_bound": 1.0, "theta_po_at_zero": 0.0}.get(case)
    if bound is not None:                                  # D9: the projection is active on every weight
        assert np.all(jm.state[weight_slices(nw)["th_po"]] == bound)


def test_observer_sees_the_limited_torque():
    """The module clips its command to +-U_MAX (docs/derivation.md, torque limit): Eq (8) and the next
    sample's regressor of Eq (22) use the clipped torque."""
    nw = small_networks()
    p, x0 = param_row(U_MAX=1.5), state_row(nw)
    jm, u = observer_step(p, x0, nw, u_given=-2.7)
    assert u == -1.5
    want = observer_by_hand(p, x0, nw, SIGNALS["q"], SIGNALS["dq"], u=-1.5)
    compare(jm.state, x0, nw, {**want, "U": -1.5}, untouched=CONTROLLER_COLUMNS)


@pytest.mark.parametrize("where, x_go, eta_sign, moves", [
    ("below_the_band_pushed_further_down", -1.2, 1.0, False),
    ("below_the_band_pushed_back_in", -1.2, -1.0, True),
    ("above_the_band_pushed_further_up", 4.0, -1.0, False),
    ("above_the_band_pushed_back_in", 4.0, 1.0, True),
])
def test_observer_g_projection(where, x_go, eta_sign, moves):
    """D9: g-hat_io is clipped to its band in Eqs (8), (26), and an adaptation step of Eq (22) that would
    push it further out is skipped. e_i2 < 0 and u_(k-1) > 0 here, so eta_go > 0 lowers g-hat."""
    nw = small_networks()
    p = param_row(ETA_GO=eta_sign * 40.0)
    x0 = state_row(nw, th_go=x_go, X2_HAT=-0.7)           # e2 = -0.11
    g_nom = 1.0 / p[L.M_NOM]
    g_raw = g_nom + x_go * sum(basis(nw.g, SIGNALS["q"]))
    assert g_raw < 0.2 * g_nom if x_go < 0 else g_raw > 5.0 * g_nom
    jm, _ = observer_step(p, x0, nw, u_given=-2.7)
    want = observer_by_hand(p, x0, nw, SIGNALS["q"], SIGNALS["dq"], u=-2.7)
    compare(jm.state, x0, nw, want, untouched=CONTROLLER_COLUMNS)
    assert jm.state[L.G_HAT_O] == pytest.approx((0.2 if x_go < 0 else 5.0) * g_nom, rel=1e-15)
    th = weight_slices(nw)["th_go"]
    assert (not np.array_equal(jm.state[th], x0[th])) == moves


def test_observer_is_the_same_under_every_controller():
    """The DSMO runs, unchanged, whatever the controller: with DFTC the same hand values hold for the
    torque the controller returned."""
    nw = small_networks()
    p, x0 = param_row(), state_row(nw)
    jm = JointModule(p, nw, TS)
    jm.state[:] = x0
    u = jm.step(*SIGNALS.values())
    want = observer_by_hand(p, x0, nw, SIGNALS["q"], SIGNALS["dq"], u=u)
    compare(jm.state, x0, nw, want)
