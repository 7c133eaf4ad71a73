"""The scenario -> parameter row mapping (sim.joint_params), field by field.

Every [observer], [controller], [baselines], friction and torque-limit field gets a value that no
other field has, so a field read into the wrong column (the controller's eta_f from the observer
table, say) shows as a wrong number in that column. The derived columns are checked by their
formulas in docs/derivation.md: the module's nominal model (D2, with the armature), the PID
gains from the bandwidth, the SMC gain and the computed-torque gains (D18). The test also
asserts that it has checked every column of the row, so a new column needs a line here.
"""
import math

import numpy as np
import pytest

from dftc.engine import layout as L
from dftc.io import scenario
from dftc.engine import sim
from dftc.robot.closed_form import config_a_params, two_link_G, two_link_M

OBSERVER = {"kappa1": 11.1, "kappa2": 31.2, "sigma": 0.0213, "eta_f": 0.0214, "eta_g": 0.0215, "eta_p": 0.0116,
            "lambda": 1.17, "theta_p_max": 10.18, "leakage": 0.0119, "e_leakage": 0.0191, "weight_bound": 41.1,
            "level": "torque_sensor", "bandwidth": 301.9}
CONTROLLER = {"k1": 0.0021, "k2": 202.2, "rho1": 10.23, "rho2": 200.24, "mu": 0.0125, "eta_f": 0.00126,
              "eta_g": 0.00127, "eta_p": 500.28, "boundary_layer": 0.0029, "p_deadzone": 0.053,
              "theta_p_max": 20.31, "leakage": 0.0132, "e_leakage": 0.0231, "weight_bound": 42.3,
              "g_band": [0.232, 5.33], "compensate": False, "nominal_model": False,
              "kind": "smc", "regime": "paper"}
BASELINES = {"pid": {"bandwidth": 30.41}, "computed_torque": {"bandwidth": 29.42},
             "smc": {"lambda": 20.43, "gain": 50.44, "boundary_layer": 0.0545}}
JOINTS = [
    {"friction": {"viscous": 1.01, "coulomb": 2.02, "position_amplitude": 10.03, "position_frequency": 3.04,
                  "coulomb_velocity": 0.0105},
     "rotor_inertia": 0.00106, "gear_ratio": 7.07, "torque_limit": 80.08},
    {"friction": {"viscous": 1.21, "coulomb": 1.12, "position_amplitude": 5.13, "position_frequency": 2.14,
                  "coulomb_velocity": 0.0225},
     "rotor_inertia": 0.00216, "gear_ratio": 5.17, "torque_limit": 40.18},
]


def _scenario(**tables) -> scenario.Scenario:
    raw = scenario.shipped("paper_config_a").to_dict()
    raw["robot"] = {"model": "config_a_chain", "joints": JOINTS}
    raw.update(observer=OBSERVER, controller=CONTROLLER, baselines=BASELINES)
    for k, v in tables.items():
        raw[k] = {**raw[k], **v}
    return scenario.from_dict(raw)


def _rows(sc):
    return sim.build(sc).params


def _nominal_model(i: int) -> dict:
    """D2 from the closed-form model of configuration A (docs/models.md), not the chain: M_i = M_ii and
    G_i = G_i(q) with the other joint at 0; the module adds its armature N^2 J_m (derivation.md, rotor inertia)."""
    p, M, G = config_a_params(), np.zeros((2, 2)), np.zeros(2)
    two_link_M(p, np.zeros(2), M)
    armature = JOINTS[i]["gear_ratio"] ** 2 * JOINTS[i]["rotor_inertia"]
    g_at = []
    for qi in (0.0, 0.5 * math.pi, math.pi):
        q = np.zeros(2)
        q[i] = qi
        two_link_G(p, q, G)
        g_at.append(G[i])
    # G_i(q_i) = a sin q_i + b cos q_i + c through its values at 0, pi/2, pi
    c = 0.5 * (g_at[0] + g_at[2])
    return {"M": M[i, i] + armature, "J": armature, "a": g_at[1] - c, "b": 0.5 * (g_at[0] - g_at[2]), "c": c}


def expected_row(i: int) -> dict:
    """Column name -> value, from the tables above and the formulas of docs/derivation.md."""
    ob, ct, bl, jt, fr = OBSERVER, CONTROLLER, BASELINES, JOINTS[i], JOINTS[i]["friction"]
    nm = _nominal_model(i)
    m, w_pid, w_ct = nm["M"], bl["pid"]["bandwidth"], bl["computed_torque"]["bandwidth"]
    return {
        "KAPPA1": ob["kappa1"], "KAPPA2": ob["kappa2"], "SIGMA": ob["sigma"], "ETA_FO": ob["eta_f"],
        "ETA_GO": ob["eta_g"], "ETA_PO": ob["eta_p"], "LAMBDA": ob["lambda"], "PO_MAX": ob["theta_p_max"],
        "LEAKAGE_O": ob["leakage"], "E_LEAKAGE_O": ob["e_leakage"], "WEIGHT_BOUND_O": ob["weight_bound"],
        "OBS_LEVEL": L.OBS_TORQUE_SENSOR, "OBS_BW": ob["bandwidth"], "MODEL_BASED_BW": ob["bandwidth"],
        "MOMENTUM_BW": ob["bandwidth"],
        "NEEDS_TAU": 1.0, "GIVEN_FAULT": 0.0, "GIVEN_TORQUE": 0.0,     # the torque-sensor level reads its sensor
        "K1": ct["k1"], "K2": ct["k2"], "RHO1": ct["rho1"], "RHO2": ct["rho2"], "MU": ct["mu"],
        "ETA_F": ct["eta_f"], "ETA_G": ct["eta_g"], "ETA_P": ct["eta_p"], "PHI": ct["boundary_layer"],
        "P_DEADZONE": ct["p_deadzone"], "P_MAX": ct["theta_p_max"], "G_LO": ct["g_band"][0],
        "LEAKAGE": ct["leakage"], "E_LEAKAGE": ct["e_leakage"], "WEIGHT_BOUND": ct["weight_bound"],
        "G_HI": ct["g_band"][1], "COMPENSATE": 0.0, "USE_NOMINAL": 0.0, "CTRL_KIND": L.CTRL_SMC,
        "FV": fr["viscous"], "FC": fr["coulomb"], "FP_AMP": fr["position_amplitude"],
        "FP_FREQ": fr["position_frequency"], "FVC": fr["coulomb_velocity"], "U_MAX": jt["torque_limit"],
        "M_NOM": m, "G_NOM": 1.0 / m, "J_ROT": nm["J"],                                   # D2, Eq (5)
        "GRAV_SIN": nm["a"], "GRAV_COS": nm["b"], "GRAV_CONST": nm["c"],                  # D2
        "PID_KP": 3.0 * m * w_pid ** 2, "PID_KI": m * w_pid ** 3, "PID_KD": 3.0 * m * w_pid,   # D18 pid
        "SMC_LAMBDA": bl["smc"]["lambda"], "SMC_K": m * bl["smc"]["gain"],                     # D18 smc
        "SMC_PHI": bl["smc"]["boundary_layer"],
        "CT_KP": w_ct ** 2, "CT_KD": 2.0 * w_ct,                                               # D18 computed torque
    }


# the state columns a module records (layout.RECORDED): at the torque-sensor level the DSMO runs
# beside the estimating observer and fills x1_hat .. e2; the smc controller records no s_p, s_v
RECORDED = (L.X1_HAT, L.X2_HAT, L.DELTA_HAT, L.G_HAT_O, L.E2, L.ZERO, L.ZERO)


def test_every_field_lands_in_its_column():
    rows = _rows(_scenario())
    assert rows.shape == (2, L.N_PARAMS)
    for i in range(2):
        want = {getattr(L, k): v for k, v in expected_row(i).items()}
        want.update({L.REC + k: float(c) for k, c in enumerate(RECORDED)})
        assert sorted(want) == list(range(L.N_PARAMS)), "a column is not checked"
        for col, v in want.items():
            assert rows[i, col] == pytest.approx(v, rel=1e-12, abs=0.0), (i, col)


def test_the_values_are_distinct_so_that_a_swap_shows():
    """The check above is only as good as its values: no two table fields share one."""
    values = [v for t in (OBSERVER, CONTROLLER) for v in t.values() if isinstance(v, float)]
    values += [v for t in BASELINES.values() for v in t.values()]
    values += [v for j in JOINTS for v in (*j["friction"].values(), j["rotor_inertia"], j["gear_ratio"],
                                          j["torque_limit"])]
    values += CONTROLLER["g_band"]
    assert len(values) == len(set(values))


def test_nominal_model_of_configuration_a_is_the_printed_one():
    """D2 on the paper's numbers: M_1 = 0.6066 + 0.36, M_2 = 0.1233, G_1 = -23.52 sin q_1, G_2 = -5.88 sin q_2
    (docs/models.md), without rotor inertia."""
    rows = _rows(scenario.shipped("paper_config_a"))
    for i, (m, a) in enumerate(((0.9666, -23.52), (0.1233, -5.88))):
        assert rows[i, L.M_NOM] == pytest.approx(m, rel=1e-12)
        assert rows[i, L.G_NOM] == pytest.approx(1.0 / m, rel=1e-12)
        assert rows[i, L.GRAV_SIN] == pytest.approx(a, rel=1e-12)
        assert abs(rows[i, L.GRAV_COS]) < 1e-12 and abs(rows[i, L.GRAV_CONST]) < 1e-12
        assert rows[i, L.J_ROT] == 0.0 and rows[i, L.U_MAX] == math.inf


@pytest.mark.parametrize("compensate, nominal", [(True, True), (True, False), (False, True)])
def test_switches_map_to_one_and_zero(compensate, nominal):
    rows = _rows(_scenario(controller={"compensate": compensate, "nominal_model": nominal}))
    assert list(rows[:, L.COMPENSATE]) == [float(compensate)] * 2
    assert list(rows[:, L.USE_NOMINAL]) == [float(nominal)] * 2


@pytest.mark.parametrize("level, code", [("local", L.OBS_LOCAL), ("torque_sensor", L.OBS_TORQUE_SENSOR),
                                         ("model_based", L.OBS_MODEL_BASED)])
def test_observer_level_codes(level, code):
    assert list(_rows(_scenario(observer={"level": level}))[:, L.OBS_LEVEL]) == [code, code]


@pytest.mark.parametrize("kind, code", [("dftc", L.CTRL_DFTC), ("pid", L.CTRL_PID),
                                        ("computed_torque", L.CTRL_COMPUTED_TORQUE), ("smc", L.CTRL_SMC)])
def test_controller_kind_codes(kind, code):
    assert list(_rows(_scenario(controller={"kind": kind}))[:, L.CTRL_KIND]) == [code, code]


def test_practical_regime_keeps_what_the_file_writes():
    """regime = practical fills only the keys the table leaves out (regimes.PRACTICAL); the written ones
    map as written."""
    from dftc.studies.regimes import PRACTICAL
    written = _rows(_scenario(controller={"regime": "practical"}))
    assert np.array_equal(written, _rows(_scenario()))
    ct = {k: v for k, v in CONTROLLER.items() if k not in PRACTICAL}
    raw = _scenario().to_dict()
    raw["controller"] = {**ct, "regime": "practical"}
    filled = _rows(scenario.from_dict(raw))
    cols = {"rho2": L.RHO2, "boundary_layer": L.PHI, "mu": L.MU, "eta_p": L.ETA_P}
    assert set(cols) == set(PRACTICAL)
    for key, col in cols.items():
        assert list(filled[:, col]) == [PRACTICAL[key]] * 2, key
