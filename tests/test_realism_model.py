"""The modules' nominal model is apart from the plant ([uncertainty]; engine/arm_model.py): the module
rows move by exactly the declared factors while the plant stays the truth, spreads are seeded
uniform draws, the payload is the plant's alone (Pinocchio as the reference), a pick-up changes
the plant at its time and nothing before it, and the Stribeck term is the plant's alone."""
from __future__ import annotations

import functools
import math

import numpy as np
import pinocchio as pin
import pytest
from scipy import stats

from dftc.engine import arm_model
from dftc.engine import batch, layout as L, sim
from dftc.robot import friction as fr
from dftc.robot.plant import local_array
from dftc.robot.chain import forward_dynamics, gravity_vector, mass_matrix, to_pinocchio, workspace_size
from dftc.io.scenario import ScenarioError, shipped
from dftc.io.trace import SIGNALS

from helpers import shortened

# (scenario, joints with rotor inertia): configuration A's closed form (which any [uncertainty] turns
# into its chain), its chain with rotor inertias, configuration B with rotor inertias
ARMS = [("paper_config_a", False), ("paper_config_a", True), ("paper_config_b", True)]
ARM_IDS = ["a_closed_form", "a_chain_rotors", "b_rotors"]
GRAV = (L.GRAV_SIN, L.GRAV_COS, L.GRAV_CONST)
FRICTION_SCALED = ((L.FV, fr.VISCOUS), (L.FC, fr.COULOMB), (L.FP_AMP, fr.POS_AMP))


@functools.lru_cache(maxsize=None)
def arm(name: str, rotor: bool = True):
    """A shipped arm, 0.2 s without faults; ``rotor``: every joint with a rotor inertia (armature),
    configuration A as its chain (its closed form has none)."""
    sc = shortened(shipped(name), 0.2)
    if rotor:
        changes = {f"robot.joints[{i}].rotor_inertia": 0.002 * (i + 1) for i in range(sc.n_joints)}
        if name == "paper_config_a":
            changes["robot.model"] = "config_a_chain"
        sc = sc.replace(changes)
    return sc


def arrays_equal(a, b) -> bool:
    return all(np.array_equal(x, y) for x, y in zip(a, b))


def pinocchio_local_split(chain, payload=None):
    """M_i and G_i(q_i) = a sin q_i + b cos q_i + c of Eq (2) from Pinocchio, other joints at 0:
    M_ii (armature included) and a least-squares sinusoid through G_i at 9 angles."""
    model = to_pinocchio(chain)
    if payload is not None:
        m, at = payload
        model.appendBodyToJoint(model.njoints - 1, pin.Inertia(m, np.asarray(at, float), np.zeros((3, 3))),
                                pin.SE3.Identity())
    data = model.createData()
    n = chain.n
    M = pin.crba(model, data, np.zeros(n))
    angles = np.linspace(-np.pi, np.pi, 9, endpoint=False)
    basis = np.column_stack([np.sin(angles), np.cos(angles), np.ones_like(angles)])
    out = []
    for i in range(n):
        g = []
        for a in angles:
            q = np.zeros(n)
            q[i] = a
            g.append(pin.computeGeneralizedGravity(model, data, q)[i])
        coef, *_ = np.linalg.lstsq(basis, np.array(g), rcond=None)
        assert np.allclose(basis @ coef, g, rtol=0.0, atol=1e-12 * (1.0 + np.abs(g).max()))   # a sinusoid
        out.append((M[i, i], *coef))
    return np.array(out)


def assert_rows_close(got, want, rel=1e-12):
    """Columns M, grav_sin, grav_cos, grav_const: relative to each joint's largest term."""
    scale = np.abs(want).max(axis=1, keepdims=True)
    assert np.all(np.abs(got - want) <= rel * scale), (got, want)


def params_split(params):
    return params[:, [L.M_NOM, *GRAV]]


# ----------------------------------------------------------------------------- fixed factors

@pytest.mark.parametrize("name, rotor", ARMS, ids=ARM_IDS)
def test_fixed_factors_move_the_module_rows_by_exactly_them_and_leave_the_plant(name, rotor):
    ideal = arm(name, rotor)
    sc = ideal.replace({"uncertainty.mass": 0.1, "uncertainty.inertia": 0.1, "uncertainty.rotor_inertia": 0.1,
                        "uncertainty.friction": 0.3, "uncertainty.com": [0.0, 0.0, 0.0]})
    b0, b = sim.build(ideal), sim.build(sc)
    p0, p = b0.params, b.params
    np.testing.assert_allclose(p[:, L.M_NOM], 1.1 * p0[:, L.M_NOM], rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(p[:, L.J_ROT], 1.1 * p0[:, L.J_ROT], rtol=1e-12, atol=0.0)
    assert np.all(p0[:, L.J_ROT] > 0.0) == rotor
    assert np.array_equal(p[:, L.G_NOM], 1.0 / p[:, L.M_NOM])
    scale = np.abs(p0[:, GRAV]).max()
    assert np.all(np.abs(p[:, GRAV] - 1.1 * p0[:, GRAV]) <= 1e-12 * scale)
    for col in (L.PID_KP, L.PID_KI, L.PID_KD, L.SMC_K):        # gains on the nominal inertia
        np.testing.assert_allclose(p[:, col], 1.1 * p0[:, col], rtol=1e-12, atol=0.0)
    for col, _ in FRICTION_SCALED:
        assert np.array_equal(p[:, col], p0[:, col] * (1.0 + 0.3))
    for col in (L.FP_FREQ, L.FVC):
        assert np.array_equal(p[:, col], p0[:, col])
    # every other column (the gains) does not move
    moved = [L.M_NOM, L.G_NOM, L.J_ROT, *GRAV, L.PID_KP, L.PID_KI, L.PID_KD, L.SMC_K, *(c for c, _ in FRICTION_SCALED)]
    rest = np.setdiff1d(np.arange(L.N_PARAMS), moved)
    assert np.array_equal(p[:, rest], p0[:, rest])
    # the plant is the truth, untouched
    assert arrays_equal(b.plant.chain.arrays(), b0.plant.chain.arrays())
    assert b.local == b0.local
    assert np.array_equal(b.plant.friction[:, :fr.STRIBECK + 1], b0.plant.friction[:, :fr.STRIBECK + 1])
    # the model's arrays: the declared factors, exactly
    a0, am = b0.plant.chain.arrays(), b.model.chain.arrays()
    assert np.array_equal(am.mass, a0.mass * (1.0 + 0.1)) and np.array_equal(am.inertia, a0.inertia * (1.0 + 0.1))
    assert np.array_equal(am.armature, a0.armature * (1.0 + 0.1)) and np.array_equal(am.com, a0.com)
    for _, col in FRICTION_SCALED:
        assert np.array_equal(b.model.friction[:, col], b0.plant.friction[:, col] * (1.0 + 0.3))


@pytest.mark.parametrize("name, rotor", ARMS, ids=ARM_IDS)
def test_separate_factors_and_a_com_offset_give_the_rows_pinocchio_finds_for_that_model(name, rotor):
    ideal = arm(name, rotor)
    offset = [0.01, -0.005, 0.02]
    sc = ideal.replace({"uncertainty.mass": 0.1, "uncertainty.inertia": -0.2, "uncertainty.rotor_inertia": 0.3,
                        "uncertainty.friction": -0.25, "uncertainty.com": offset,
                        "uncertainty.per_joint": [{"joint": 2, "mass": 0.4}]})
    b0, b = sim.build(ideal), sim.build(sc)
    a0, am = b0.plant.chain.arrays(), b.model.chain.arrays()
    factor = np.full(ideal.n_joints, 1.1)
    factor[1] = 1.4
    assert np.array_equal(am.mass, a0.mass * factor)
    assert np.array_equal(am.inertia, a0.inertia * (1.0 - 0.2))
    assert np.array_equal(am.armature, a0.armature * (1.0 + 0.3))
    assert np.array_equal(am.com, a0.com + np.array(offset))
    assert arrays_equal(b.plant.chain.arrays(), a0) and b.local == b0.local
    assert_rows_close(params_split(b.params), pinocchio_local_split(b.model.chain), rel=1e-10)
    assert_rows_close(params_split(b0.params), pinocchio_local_split(b0.plant.chain), rel=1e-10)
    np.testing.assert_allclose(b.params[:, L.J_ROT], 1.3 * b0.params[:, L.J_ROT], rtol=1e-12, atol=0.0)
    for col, _ in FRICTION_SCALED:
        assert np.array_equal(b.params[:, col], b0.params[:, col] * (1.0 - 0.25))


# ----------------------------------------------------------------------------- spreads

SPREADS = {"mass_spread": 0.2, "inertia_spread": 0.15, "rotor_inertia_spread": 0.1, "friction_spread": 0.3,
           "com_spread": 0.004}


def spread_scenario(seed, run=0):
    return arm("paper_config_b").replace({**{f"uncertainty.{k}": v for k, v in SPREADS.items()},
                                           "seed": seed, "run": run})


def model_errors(b, b0):
    a0, am = b0.plant.chain.arrays(), b.model.chain.arrays()
    return {
        "mass": am.mass / a0.mass - 1.0, "inertia": am.inertia[:, 0, 0] / a0.inertia[:, 0, 0] - 1.0,
        "rotor": am.armature / a0.armature - 1.0, "com": am.com - a0.com,
        **{f"friction{col}": b.model.friction[:, col] / b0.plant.friction[:, col] - 1.0
           for _, col in FRICTION_SCALED},
    }


def test_spreads_are_the_seeds_uniform_draws_per_link():
    ideal = arm("paper_config_b")
    b0 = sim.build(ideal)
    a0 = b0.plant.chain.arrays()
    n = ideal.n_joints
    errs = {}
    for seed in (1, 2, 3):
        b = sim.build(spread_scenario(seed))
        am = b.model.chain.arrays()
        d = {s: np.array([arm_model.draw(seed, i, s, h) for i in range(n)])
             for s, h in ((arm_model.D_MASS, 0.2), (arm_model.D_INERTIA, 0.15), (arm_model.D_ROTOR, 0.1))}
        assert np.array_equal(am.mass, a0.mass * (1.0 + (0.0 + d[arm_model.D_MASS])))
        assert np.array_equal(am.inertia, a0.inertia * (1.0 + (0.0 + d[arm_model.D_INERTIA]))[:, None, None])
        assert np.array_equal(am.armature, a0.armature * (1.0 + (0.0 + d[arm_model.D_ROTOR])))
        com = np.array([[arm_model.draw(seed, i, arm_model.D_COM + a, 0.004) for a in range(3)] for i in range(n)])
        assert np.array_equal(am.com, a0.com + np.zeros(3) + com)
        for signal, (_, col) in zip((arm_model.D_VISCOUS, arm_model.D_COULOMB, arm_model.D_POS_AMP), FRICTION_SCALED):
            dd = np.array([arm_model.draw(seed, i, signal, 0.3) for i in range(n)])
            assert np.array_equal(b.model.friction[:, col], b0.plant.friction[:, col] * (1.0 + 0.0 + dd))
        e = model_errors(b, b0)
        for key, h in (("mass", 0.2), ("inertia", 0.15), ("rotor", 0.1), ("com", 0.004),
                       *((f"friction{c}", 0.3) for _, c in FRICTION_SCALED)):
            assert np.all(np.abs(e[key]) <= h * (1.0 + 1e-12))
            assert len(np.unique(e[key])) == e[key].size          # differs between links (and axes)
        assert arrays_equal(b.plant.chain.arrays(), a0) and b.local == b0.local
        errs[seed] = e
        # the same seed is the same arm, whatever the run (the noise realisation)
        again = sim.build(spread_scenario(seed, run=9))
        assert arrays_equal(again.model.chain.arrays(), am) and np.array_equal(again.params, b.params)
        assert np.array_equal(again.model.friction, b.model.friction) and np.array_equal(again.hw, b.hw)
    for key in errs[1]:
        assert not np.array_equal(errs[1][key], errs[2][key]) and not np.array_equal(errs[2][key], errs[3][key])
    # the friction coefficients of a joint are drawn apart
    assert not np.array_equal(errs[1][f"friction{fr.VISCOUS}"], errs[1][f"friction{fr.COULOMB}"])


def test_the_draws_are_uniform_on_their_interval_and_the_torque_sensor_errors_are_drawn_too():
    h = 0.2
    d = np.array([arm_model.draw(seed, j, arm_model.D_MASS, h) for seed in range(1000) for j in range(4)])
    assert np.all(np.abs(d) <= h)
    assert stats.kstest(d, "uniform", args=(-h, 2 * h)).pvalue > 1e-3
    assert abs(d.mean()) <= 5.0 * h / math.sqrt(3 * d.size)
    assert arm_model.draw(5, 1, arm_model.D_MASS, 0.0) == 0.0
    from dftc.engine import hardware as H
    sc = arm("paper_config_b").replace({"sensors.torque_bias": 0.1, "sensors.torque_bias_spread": 0.15,
                                         "sensors.torque_scale": 0.01, "sensors.torque_scale_spread": 0.05,
                                         "seed": 42})
    hw = sim.build(sc).hw
    for i in range(4):
        assert hw[i, H.H_TAU_BIAS] == 0.1 + arm_model.draw(42, i, arm_model.D_TORQUE_BIAS, 0.15)
        assert hw[i, H.H_TAU_SCALE] == 0.01 + arm_model.draw(42, i, arm_model.D_TORQUE_SCALE, 0.05)
    assert len(np.unique(hw[:, H.H_TAU_BIAS])) == 4


# ----------------------------------------------------------------------------- the payload

def dftc_dynamics(arrays, q):
    n = q.shape[0]
    work, M, G = np.zeros(workspace_size(n)), np.zeros((n, n)), np.zeros(n)
    a = arrays
    mass_matrix(a.R0, a.p0, a.axis, a.mass, a.com, a.inertia, a.armature, q, M, work)
    gravity_vector(a.R0, a.p0, a.axis, a.mass, a.com, a.inertia, a.gravity, q, G, work)
    return M, G


@pytest.mark.parametrize("name, rotor", ARMS, ids=ARM_IDS)
def test_the_payload_is_the_plants_alone_and_pinocchio_agrees(name, rotor):
    ideal = arm(name, rotor)
    m, at = 1.3, [0.05, -0.02, 0.1]
    sc = ideal.replace({"uncertainty.payload_mass": m, "uncertainty.payload_com": at})
    b0, b = sim.build(ideal), sim.build(sc)
    assert b.pickup[0] < 0                           # carried from the start
    model = to_pinocchio(b0.plant.chain)
    model.appendBodyToJoint(model.njoints - 1, pin.Inertia(m, np.array(at), np.zeros((3, 3))), pin.SE3.Identity())
    data = model.createData()
    rng = np.random.default_rng(7)
    arrays = b.plant.chain.arrays()
    for _ in range(4):
        q = rng.uniform(-np.pi, np.pi, ideal.n_joints)
        M, G = dftc_dynamics(arrays, q)
        Mp = pin.crba(model, data, q)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        Gp = pin.computeGeneralizedGravity(model, data, q)
        assert np.abs(M - Mp).max() <= 1e-10 * np.abs(Mp).max()
        assert np.abs(G - Gp).max() <= 1e-10 * np.abs(Gp).max()
        M0, G0 = dftc_dynamics(b0.plant.chain.arrays(), q)
        assert np.abs(G - G0).max() > 0.05           # the payload weighs
    # the plant's own split includes it; the modules' rows are those of the arm without it
    assert_rows_close(np.array([[s["M"], s["grav_sin"], s["grav_cos"], s["grav_const"]] for s in b.local]),
                      pinocchio_local_split(b0.plant.chain, (m, at)), rel=1e-10)
    assert np.array_equal(b.params, b0.params)
    assert arrays_equal(b.model.chain.arrays(), b0.plant.chain.arrays())


def test_the_default_payload_sits_at_twice_the_last_com_and_its_spread_is_drawn():
    ideal = arm("paper_config_b")
    last = sim.build(ideal).plant.chain.links[-1]
    m, h, seed = 1.0, 0.4, 17
    b = sim.build(ideal.replace({"uncertainty.payload_mass": m, "uncertainty.payload_mass_spread": h, "seed": seed}))
    total = m + arm_model.draw(seed, 0, arm_model.D_PAYLOAD, h)
    assert total != m and abs(total - m) <= h
    got = b.plant.chain.links[-1]
    assert got.mass == pytest.approx(last.mass + total, rel=1e-15)
    np.testing.assert_allclose(got.com, (last.mass * last.com + total * 2.0 * last.com) / (last.mass + total),
                               rtol=1e-14, atol=1e-16)
    # the inertia about the combined com: parallel axes (Huygens-Steiner) of the link and the point
    d1, d2 = last.com - got.com, 2.0 * last.com - got.com
    want = last.inertia + last.mass * (d1 @ d1 * np.eye(3) - np.outer(d1, d1)) + total * (d2 @ d2 * np.eye(3)
                                                                                        - np.outer(d2, d2))
    np.testing.assert_allclose(got.inertia, want, rtol=1e-13, atol=1e-15)


# ----------------------------------------------------------------------------- pick-up

PICK_AT = 0.1


@functools.lru_cache(maxsize=None)
def pick_up_runs():
    base = arm("paper_config_b", rotor=False)
    scs = {"ideal": base,
           "none": base.replace({"uncertainty.payload_mass": 0.0, "uncertainty.payload_at": PICK_AT}),
           "pick": base.replace({"uncertainty.payload_mass": 2.0, "uncertainty.payload_at": PICK_AT}),
           "start": base.replace({"uncertainty.payload_mass": 2.0})}
    return ({k: sim.build(s) for k, s in scs.items()}, {k: sim.simulate(s) for k, s in scs.items()})


def test_a_pick_up_changes_the_plant_at_its_time_and_nothing_before_it():
    built, runs = pick_up_runs()
    assert all(tr.completed for tr in runs.values())
    t = runs["pick"].t
    before = t < PICK_AT - 1e-12
    assert before.sum() == 1000
    for s in SIGNALS:                   # the arm without a payload until then, bit for bit
        assert np.array_equal(runs["pick"].signals[s][before], runs["ideal"].signals[s][before], equal_nan=True), s
        assert np.array_equal(runs["none"].signals[s], runs["ideal"].signals[s], equal_nan=True), s
    dq = np.abs(runs["pick"].signals["dq"][~before] - runs["ideal"].signals["dq"][~before]).max(axis=0)
    assert np.all(dq > 1e-3)            # then every joint feels the new load
    assert not np.array_equal(runs["start"].signals["q"][before], runs["ideal"].signals["q"][before])
    # the modules never learn of it
    for k in ("none", "pick", "start"):
        assert np.array_equal(built[k].params, built["ideal"].params)
    # what is attached at the step of PICK_AT is the last link carried from the start
    row = built["pick"].pickup
    last = built["start"].plant.chain.links[-1]
    assert row[0] == round(PICK_AT / 1e-4)
    assert np.array_equal(row[1:14], np.array([last.mass, *last.com, *last.inertia.ravel()]))
    # and the plant's local split (the recorded coupling's) becomes that of the arm carrying it
    assert np.array_equal(row[14:], local_array(built["start"].local).ravel())
    assert built["pick"].plant.chain.links[-1].mass == built["ideal"].plant.chain.links[-1].mass


def test_a_pick_up_runs_the_same_in_a_batch():
    built, runs = pick_up_runs()
    base = arm("paper_config_b", rotor=False)
    pick = base.replace({"uncertainty.payload_mass": 2.0, "uncertainty.payload_at": PICK_AT})
    start = base.replace({"uncertainty.payload_mass": 2.0})
    names = ("pick", "start", "ideal", "pick")   # each run's own inertial arrays: one pick-up does not leak
    for name, tr in zip(names, batch.simulate_many([pick, start, base, pick], threads=2)):
        for s in SIGNALS:
            assert np.array_equal(tr.signals[s], runs[name].signals[s], equal_nan=True), (name, s)


def test_a_pick_up_the_scenario_accepts_happens_in_the_run():
    base = arm("paper_config_b", rotor=False)
    dt, end = base.simulation["dt"], base.simulation["duration"]
    try:
        b = sim.build(base.replace({"uncertainty.payload_mass": 2.0, "uncertainty.payload_at": end - 0.4 * dt}))
    except ScenarioError:
        return                                        # refused: as good
    assert 0 <= b.pickup[0] < b.n_steps


def coupling_of_eq2(b, tr, k, arrays, split):
    """Z_i of Eq (2) at sample k, from the recorded state and delivered torque: net = u_a + f_a - F,
    ddq the plant's forward dynamics, Z = net - M_i ddq_i - G_i(q_i) with ``split`` (n, 4)."""
    s = tr.signals
    q, dq = s["q"][k], s["dq"][k]
    n = q.shape[0]
    net = np.array([s["u_actuator"][k, i] + s["f_a"][k, i] - fr.plant_friction(b.plant.friction[i], q[i], dq[i])
                    for i in range(n)])
    ddq = np.zeros(n)
    a = arrays
    forward_dynamics(a.R0, a.p0, a.axis, a.mass, a.com, a.inertia, a.gravity, a.armature, q, dq, net, ddq,
                     np.zeros(workspace_size(n)))
    g = split[:, 1] * np.sin(q) + split[:, 2] * np.cos(q) + split[:, 3]
    return net - split[:, 0] * ddq - g


def split_array(local):
    return np.array([[s["M"], s["grav_sin"], s["grav_cos"], s["grav_const"]] for s in local])


def test_the_recorded_coupling_is_eq2_of_the_plant_carrying_its_payload():
    built, runs = pick_up_runs()
    b, tr = built["start"], runs["start"]
    for k in (0, 700, 1500, 1999):
        z = coupling_of_eq2(b, tr, k, b.plant.chain.arrays(), split_array(b.local))
        np.testing.assert_allclose(tr.signals["coupling"][k], z, rtol=0.0, atol=1e-9 * (1.0 + np.abs(z).max()))


def test_the_recorded_coupling_after_a_pick_up_is_eq2_of_the_plant_after_it():
    built, runs = pick_up_runs()
    b, tr = built["pick"], runs["pick"]
    after = built["start"]               # the same plant from the start: its arrays and split
    k = 1500
    z = coupling_of_eq2(b, tr, k, after.plant.chain.arrays(), split_array(after.local))
    np.testing.assert_allclose(tr.signals["coupling"][k], z, rtol=0.0, atol=1e-9 * (1.0 + np.abs(z).max()))


# ----------------------------------------------------------------------------- Stribeck

def test_stribeck_friction_is_in_the_plant_only():
    ideal = arm("paper_config_b")
    s, vs, seed = 0.4, 0.08, 3
    sc = ideal.replace({"uncertainty.stribeck": s, "uncertainty.stribeck_velocity": vs, "seed": seed,
                        "uncertainty.per_joint": [{"joint": 2, "stribeck": 0.1, "stribeck_spread": 0.05},
                                                  {"joint": 4, "stribeck_velocity": 0.2}]})
    b0, b = sim.build(ideal), sim.build(sc)
    want = np.array([s, 0.1 + arm_model.draw(seed, 1, arm_model.D_STRIBECK, 0.05), s, s])
    assert np.array_equal(b.plant.friction[:, fr.STRIBECK], want)
    assert np.array_equal(b.plant.friction[:, fr.STRIBECK_VEL], [vs, vs, vs, 0.2])
    assert np.array_equal(b.plant.friction[:, :fr.STRIBECK], b0.plant.friction[:, :fr.STRIBECK])
    assert np.all(b.model.friction[:, fr.STRIBECK] == 0.0)
    assert np.array_equal(b.params, b0.params)        # no module row moves
    assert arrays_equal(b.plant.chain.arrays(), b0.plant.chain.arrays())


@pytest.mark.parametrize("coulomb_vel", [0.01, 0.0])
def test_the_plant_friction_is_eq63_plus_the_stribeck_term(coulomb_vel):
    fv, fc, pa, pf, s, vs = 1.5, 1.2, 5.0, 2.0, 0.4, 0.05
    row = np.array([fv, fc, pa, pf, coulomb_vel, s, vs])
    sgn = (lambda v: math.tanh(v / coulomb_vel)) if coulomb_vel > 0 else (lambda v: float(np.sign(v)))
    for q, dq in ((0.3, 0.0), (0.3, 0.004), (-1.1, -0.03), (0.7, 0.05), (2.0, -0.2), (0.1, 3.0)):
        eq63 = fv * dq + pa * math.sin(pf * q) + fc * sgn(dq)
        want = eq63 + s * math.exp(-(dq / vs) ** 2) * sgn(dq)
        assert fr.plant_friction(row, q, dq) == pytest.approx(want, rel=1e-14, abs=1e-15)
        assert fr.plant_friction(np.array([*row[:5], 0.0, vs]), q, dq) == pytest.approx(eq63, rel=1e-14, abs=1e-15)
