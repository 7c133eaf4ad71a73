"""Baseline controllers: decentralized PID, per-joint SMC, centralized computed torque; and the
centralized model terms (M^-1 by columns of the plant's forward dynamics)."""
import numpy as np
import pytest

from dftc.engine import layout as L
from dftc.engine.central import free_motion
from dftc.engine.joint_module import JointModule
from dftc.studies.regimes import PRACTICAL, variant
from dftc.robot.chain import gravity_vector, mass_matrix, workspace_size
from dftc.robot.friction import friction_eq63
from dftc.io.component_specs import specs
from dftc.io.scenario import from_dict, shipped
from dftc.engine.sim import build, simulate


def _short(name, controller, duration, q0_offset=None, faults=False):
    raw = variant(shipped(name), controller, "paper", "local", faults=faults).to_dict()
    raw["simulation"]["duration"] = duration
    if q0_offset is not None:
        sc = from_dict(raw)
        b = build(sc)
        raw["simulation"]["q0"] = list(b.q0 + np.array(q0_offset))
        raw["simulation"]["dq0"] = list(b.dq0)
    return from_dict(raw)


def test_pid_gains_place_three_poles_at_minus_the_bandwidth():
    sc = _short("paper_config_a", "pid", 1.0)
    b = build(sc)
    w = sc.baselines["pid"]["bandwidth"]
    for p in b.params:
        M = p[L.M_NOM]
        # M s^3 + KD s^2 + KP s + KI = M (s + w)^3
        assert np.allclose(np.roots([M, p[L.PID_KD], p[L.PID_KP], p[L.PID_KI]]), -w, atol=1e-3 * w)


def test_pid_module_step_is_the_pid_law_on_its_own_signals():
    sc = _short("paper_config_a", "pid", 1.0)
    b = build(sc)
    p = b.params[0]
    jm = JointModule(p, b.networks, Ts=1e-4)
    jm.reset(0.0, 0.0)
    e1, de1 = 0.01, -0.2
    u1 = jm.step(0.0, 0.0, e1, de1, 0.0)
    assert u1 == pytest.approx(p[L.PID_KP] * e1 + p[L.PID_KD] * de1, rel=1e-12)
    u2 = jm.step(0.0, 0.0, e1, de1, 0.0)                      # the integral now holds Ts e1
    assert u2 - u1 == pytest.approx(p[L.PID_KI] * 1e-4 * e1, rel=1e-9)


def test_computed_torque_gives_the_critically_damped_error_of_the_nominal_model():
    """Exact model, no fault: e'' + 2 w e' + w^2 e = 0, so e(t) = e0 (1 + w t) exp(-w t) with
    de(0) = 0, up to the zero-order hold of the torque (w Ts = 0.003)."""
    e0 = np.array([0.02, -0.01])
    sc = _short("paper_config_a", "computed_torque", 0.5, q0_offset=-e0)
    w = sc.baselines["computed_torque"]["bandwidth"]
    tr = simulate(sc)
    e = tr.q_d - tr.q
    analytic = e0[None, :] * ((1.0 + w * tr.t) * np.exp(-w * tr.t))[:, None]
    assert np.max(np.abs(e - analytic)) <= 0.01 * np.max(np.abs(e0))
    assert np.max(np.abs(e[tr.t > 0.4])) < 0.01 * np.max(np.abs(e0))


def test_smc_keeps_each_joint_inside_its_boundary_layer():
    """Per-joint SMC: after reaching, |s_i| <= phi, hence |e_i| <= phi / lambda."""
    sc = _short("paper_config_b", "smc", 3.0)
    tr = simulate(sc)
    lam, phi = sc.baselines["smc"]["lambda"], sc.baselines["smc"]["boundary_layer"]
    e = tr.q_d - tr.q
    dqd = np.gradient(tr.q_d, tr.t, axis=0)
    s = (dqd - tr.dq) + lam * e
    late = tr.t >= 1.0
    assert np.max(np.abs(s[late])) <= phi * 1.05
    assert np.max(np.abs(e[late])) <= phi / lam


def test_free_motion_columns_invert_the_mass_matrix_and_give_the_free_acceleration():
    """The centralized terms against CRBA (mass_matrix) and the gravity vector, configuration B."""
    b = build(shipped("paper_config_b"))
    cf, chain = b.plant.compiled()
    a = b.plant.chain.arrays()
    n = b.plant.n
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(-1.0, 1.0, n)
        dq = np.zeros(n)
        a0, col, Minv, tau = np.zeros(n), np.zeros(n), np.zeros((n, n)), np.zeros(n)
        free_motion(cf, chain, b.plant.workspace(), b.plant.friction, q, dq, tau, col, a0, Minv)
        M = np.zeros((n, n))
        G = np.zeros(n)
        work = np.zeros(workspace_size(n))
        mass_matrix(a.R0, a.p0, a.axis, a.mass, a.com, a.inertia, a.armature, q, M, work)
        gravity_vector(a.R0, a.p0, a.axis, a.mass, a.com, a.inertia, a.gravity, q, G, work)
        F = np.array([friction_eq63(*b.plant.friction[i, [0, 1, 2, 3, 4]], q[i], 0.0) for i in range(n)])
        assert np.allclose(Minv @ M, np.eye(n), atol=1e-10)
        assert np.allclose(M @ a0, -(G + F), atol=1e-9 * max(1.0, np.max(np.abs(G))))


def test_practical_preset_fills_only_what_the_table_does_not_write():
    raw = shipped("paper_config_a").to_dict()
    raw["controller"] = {"regime": "practical", "rho2": 7.0}
    ct = from_dict(raw).controller
    assert ct["rho2"] == 7.0
    for k, v in PRACTICAL.items():
        if k != "rho2":
            assert ct[k] == v
    v = variant(shipped("paper_config_a"), "dftc_nocomp", "practical", "model_based")
    assert v.controller["compensate"] is False and v.observer["level"] == "model_based"
    assert all(v.controller[k] == x for k, x in PRACTICAL.items())
    assert from_dict(v.to_dict()).controller == v.controller      # round trip


def test_variants_keep_the_gains_a_practical_file_writes():
    """A practical-regime file that sets rho2, mu, boundary_layer and eta_p keeps them in its own
    regime's variants; its paper-regime variants take the printed values of those keys."""
    raw = shipped("paper_config_a").to_dict()
    own = {"rho2": 9.0, "mu": 40.0, "boundary_layer": 0.02, "eta_p": 3.0}
    raw["controller"] = {"regime": "practical", **own, "k2": 150.0}
    sc = from_dict(raw)
    for controller in ("dftc", "dftc_nocomp"):
        for observer in ("local", "torque_sensor", "model_based"):
            for faults in (True, False):
                v = variant(sc, controller, "practical", observer, faults)
                assert {k: v.controller[k] for k in own} == own, (controller, observer)
                assert v.controller["k2"] == 150.0 and v.controller["compensate"] is (controller == "dftc")
                p = variant(sc, controller, "paper", observer, faults)
                assert {k: p.controller[k] for k in own} == {k: specs()["controller"][k][1] for k in own}
                assert p.controller["k2"] == 150.0 and p.controller["regime"] == "paper"
    pid = variant(sc, "pid", "paper", "local")
    assert pid.controller["kind"] == "pid" and {k: pid.controller[k] for k in own} == own


def test_bad_controller_kind_is_a_one_line_error():
    raw = shipped("paper_config_a").to_dict()
    raw["controller"]["kind"] = "lqr"
    from dftc.io.scenario import ScenarioError
    with pytest.raises(ScenarioError, match=r"controller.kind: must be one of"):
        from_dict(raw)


def test_regime_sweep_presets_change_only_their_keys():
    from dftc.studies.regime_sweep import PRESETS, _scenario
    assert PRESETS[1] == ("practical (chosen)", {})
    sc = _scenario("paper_config_a", {"mu": 20.0}, "dftc_nocomp")
    assert sc.controller["mu"] == 20.0 and sc.controller["compensate"] is False
    assert sc.observer["level"] == "torque_sensor" and sc.controller["regime"] == "practical"
    assert all(sc.controller[k] == v for k, v in PRACTICAL.items() if k != "mu")
    paper = _scenario("paper_config_a", None, "dftc")
    assert paper.controller["rho2"] == shipped("paper_config_a").controller["rho2"]


def test_pid_integral_stops_while_the_command_is_at_its_limit_and_pushes_further():
    sc = _short("paper_config_a", "pid", 1.0)
    b = build(sc)
    p = b.params[0].copy()
    p[L.U_MAX] = 1.0
    jm = JointModule(p, b.networks, Ts=1e-4)
    jm.reset(0.0, 0.0)
    for _ in range(5):                                   # e = 0.5 rad: KP e >> 1 N m, saturated
        assert jm.step(0.0, 0.0, 0.5, 0.0, 0.0) == 1.0
    assert jm.state[L.PID_INT] == 0.0
    jm.state[L.PID_INT] = 10.0 / p[L.PID_KI]             # the integral alone asks for +10 N m
    jm.step(0.0, 0.0, -1e-4, 0.0, 0.0)                   # saturated at +1 while e < 0: unwinding is allowed
    assert jm.state[L.PID_INT] == pytest.approx(10.0 / p[L.PID_KI] - 1e-4 * 1e-4, rel=1e-12)
    jm.state[L.PID_INT] = 0.0
    jm.step(0.0, 0.0, 1e-6, 0.0, 0.0)                    # unsaturated: integrates Ts e
    assert jm.state[L.PID_INT] == pytest.approx(1e-10, rel=1e-9)


def test_paper_variant_of_a_practical_scenario_has_the_printed_gains():
    CONTROLLER = specs()["controller"]
    raw = shipped("paper_config_a").to_dict()
    raw["controller"] = {"regime": "practical"}
    sc = from_dict(raw)
    assert sc.controller["mu"] == PRACTICAL["mu"]
    v = variant(sc, "dftc", "paper", "local")
    assert v.controller["regime"] == "paper"
    assert all(v.controller[k] == CONTROLLER[k][1] for k in PRACTICAL)


def test_joint_module_asks_for_the_inputs_its_level_needs():
    b = build(variant(shipped("paper_config_a"), "computed_torque", "paper", "torque_sensor"))
    jm = JointModule(b.params[0], b.networks, Ts=1e-4)
    jm.reset(0.0, 0.0)
    with pytest.raises(ValueError, match="needs tau_s, u_given at every step"):
        jm.step(0.0, 0.0, 0.0, 0.0, 0.0, tau_s=1.0)
    assert jm.step(0.0, 0.0, 0.0, 0.0, 0.0, tau_s=1.0, u_given=2.5) == 2.5   # the centralized command
