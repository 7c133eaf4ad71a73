"""Seeds: the same (seed, run) replays bit for bit in single runs and in batches with 1 and 2
threads in any order; different seeds are different arms and independent noise; a different run
of a seed is the same arm with other noise; the ideal preset is the engine before the realism
layer, bit for bit (tests/data/ideal_fingerprints.json)."""
from __future__ import annotations

import functools
import hashlib
import json
import math
from pathlib import Path

import numba
import numpy as np
import pytest

from dftc.engine import batch, sim
from dftc.io import scenario as S
from dftc.io.trace import SIGNALS

from helpers import shortened

FINGERPRINTS = json.loads((Path(__file__).parent / "data" / "ideal_fingerprints.json").read_text())
OLD_SIGNALS = ("q", "q_d", "dq", "u", "f_a", "f_a_hat", "coupling", "x1_hat", "x2_hat", "delta_hat", "g_hat_o",
               "e2", "s_p", "s_v")
assert OLD_SIGNALS == SIGNALS[:14]


def fingerprint(tr) -> str:
    h = hashlib.sha256()
    for name in OLD_SIGNALS:
        h.update(np.ascontiguousarray(tr.signals[name]).tobytes())
    h.update(tr.t.tobytes())
    return h.hexdigest()


def assert_same_trace(a, b):
    assert a.completed == b.completed and a.steps == b.steps
    assert a.t.tobytes() == b.t.tobytes()
    for name in SIGNALS:
        assert np.ascontiguousarray(a.signals[name]).tobytes() == np.ascontiguousarray(b.signals[name]).tobytes(), name


@functools.lru_cache(maxsize=None)
def realistic():
    """Configuration A under the realistic preset, 0.3 s at 1 kHz, with gains that hold at that
    period with a sample of delay; torque-sensor level, so that the torque noise acts."""
    sc = shortened(S.shipped("paper_config_a"), 0.3, onset=0.15)
    return sc.replace({"preset": "realistic", "simulation.control_period": 1e-3, "controller.regime": "practical",
                       "controller.k2": 20.0, "controller.mu": 20.0, "controller.rho2": 2.0, "controller.eta_g": 0.0,
                       "observer.level": "torque_sensor", "seed": 12345})


@functools.lru_cache(maxsize=None)
def single(seed: int, run: int = 0):
    tr = sim.simulate(realistic().replace({"seed": seed, "run": run}))
    assert tr.completed, tr.message
    return tr


# ----------------------------------------------------------------------------- replay

def test_the_realistic_preset_is_not_ideal():
    sc = realistic()
    assert not sc.is_ideal() and sc.sensors["delay"] == 1 and sc.uncertainty["payload_mass"] == 1.0
    assert sc.simulation["control_period"] == 1e-3 and len(single(12345).t) == 300


def test_the_same_seed_replays_bit_for_bit_in_single_runs():
    again = sim.simulate(realistic())
    assert_same_trace(single(12345), again)


@pytest.mark.parametrize("threads, order", [(1, (0, 1, 2, 3)), (2, (3, 2, 1, 0)), (2, (1, 3, 0, 2))])
def test_the_same_seed_replays_bit_for_bit_in_batches(threads, order):
    if threads > numba.config.NUMBA_NUM_THREADS:
        pytest.skip(f"numba may use {numba.config.NUMBA_NUM_THREADS} thread(s)")
    keys = [(12345, 0), (7, 0), (12345, 4), (99, 2)]
    keys = [keys[k] for k in order]
    runs = batch.simulate_many([realistic().replace({"seed": s, "run": r}) for s, r in keys], threads=threads)
    for (seed, run), tr in zip(keys, runs):
        assert_same_trace(single(seed, run), tr)


# ----------------------------------------------------------------------------- different seeds and runs

def test_different_seeds_are_different_arms_and_different_noise():
    b1, b2 = sim.build(realistic().replace("seed", 1)), sim.build(realistic().replace("seed", 2))
    assert not np.array_equal(b1.params, b2.params)
    assert not np.array_equal(b1.model.chain.arrays().mass, b2.model.chain.arrays().mass)
    assert not np.array_equal(b1.hw, b2.hw)                         # the drawn torque-sensor biases
    t1, t2 = single(1), single(2)
    assert not np.array_equal(t1.signals["q"], t2.signals["q"])
    assert not np.array_equal(t1.signals["tau_s_sensed"], t2.signals["tau_s_sensed"])


def test_another_run_of_a_seed_is_the_same_arm_with_other_noise():
    b0, b4 = sim.build(realistic()), sim.build(realistic().replace("run", 4))
    assert np.array_equal(b0.params, b4.params) and np.array_equal(b0.hw, b4.hw)
    assert all(np.array_equal(x, y) for x, y in zip(b0.model.chain.arrays(), b4.model.chain.arrays()))
    assert all(np.array_equal(x, y) for x, y in zip(b0.plant.chain.arrays(), b4.plant.chain.arrays()))
    assert np.array_equal(b0.plant.friction, b4.plant.friction) and np.array_equal(b0.model.friction, b4.model.friction)
    assert list(b4.key) == [12345, 4]
    t0, t4 = single(12345), single(12345, 4)
    # the first sample is read before any noise acts on the closed loop: the same state, other noise
    assert np.array_equal(t0.signals["tau_s"][0], t4.signals["tau_s"][0])
    assert not np.array_equal(t0.signals["tau_s_sensed"], t4.signals["tau_s_sensed"])
    assert not np.array_equal(t0.signals["q"], t4.signals["q"])


# ----------------------------------------------------------------------------- independence of the streams

NOISE = 0.05


@functools.lru_cache(maxsize=None)
def noise_of(seed: int, run: int = 0) -> np.ndarray:
    """(N, 2, 2) the torque-sensor and measured-velocity noise each joint read in 0.25 s of
    configuration A (2500 samples): the sensed minus the true signal."""
    sc = shortened(S.shipped("paper_config_a"), 0.25).replace({
        "sensors.torque_noise": NOISE, "sensors.velocity_noise": NOISE, "observer.level": "torque_sensor",
        "seed": seed, "run": run})
    tr = sim.simulate(sc)
    assert tr.completed and len(tr.t) == 2500
    s = tr.signals
    return np.stack([s["tau_s_sensed"] - s["tau_s"], s["dq_sensed"] - s["dq"]], axis=1)


def test_the_noise_streams_of_seeds_runs_joints_and_signals_are_uncorrelated():
    streams = {}
    for seed, run in ((1, 0), (2, 0), (1, 1), (2**63 - 1, 2**32 - 1)):
        e = noise_of(seed, run)
        for sig in range(2):
            for j in range(2):
                streams[(seed, run, sig, j)] = e[:, sig, j]
    keys = list(streams)
    n = len(streams[keys[0]])
    bound = 5.0 / math.sqrt(n)
    for x in streams.values():
        assert abs(x.std() - NOISE) <= 5.0 * NOISE / math.sqrt(2 * n)
    worst = 0.0
    for a in range(len(keys)):
        for b in range(a + 1, len(keys)):
            rho = np.corrcoef(streams[keys[a]], streams[keys[b]])[0, 1]
            worst = max(worst, abs(rho))
    # 120 pairs of independent streams: the largest |rho| stays below the 5-sigma bound
    assert worst <= bound, worst


# ----------------------------------------------------------------------------- the ideal preset

@functools.lru_cache(maxsize=None)
def fingerprint_scenarios():
    """The scenarios of tests/data/ideal_fingerprints.json, as the engine before the realism layer ran them."""
    A = shortened(S.shipped("paper_config_a"), 1.0, onset=0.5)
    Bc = shortened(S.shipped("paper_config_b"), 0.3, onset=0.15)
    out = {}
    for nm, sc in (("a", A), ("b", Bc)):
        for lvl in ("local", "torque_sensor", "model_based"):
            out[f"{nm}_{lvl}"] = sc.replace("observer.level", lvl)
        for kind in ("pid", "smc", "computed_torque"):
            out[f"{nm}_{kind}"] = sc.replace("controller.kind", kind)
    return out


@pytest.mark.parametrize("key", [k for k in FINGERPRINTS if k != "batch_a"])
def test_the_ideal_preset_is_the_engine_before_the_realism_layer(key):
    sc = fingerprint_scenarios()[key]
    assert sc.is_ideal() and sc.preset == "ideal"
    assert fingerprint(sim.simulate(sc)) == FINGERPRINTS[key]


def test_the_ideal_preset_is_the_same_engine_in_a_batch_and_whatever_its_seed():
    scs = fingerprint_scenarios()
    trs = batch.simulate_many([scs[k] for k in ("a_local", "a_torque_sensor", "a_model_based")])
    assert [fingerprint(tr) for tr in trs] == FINGERPRINTS["batch_a"]
    # nothing random in the ideal world: an explicit preset, a seed and a run change nothing
    sc = scs["a_local"].replace({"preset": "ideal", "seed": 99, "run": 7})
    assert fingerprint(sim.simulate(sc)) == FINGERPRINTS["a_local"]


# ----------------------------------------------------------------------------- calibration runs

def test_the_calibration_runs_are_the_same_arm_with_noise_of_their_own():
    """fdi's thresholds come from calibration_runs fault-free runs: the seed's arm, runs after the
    run's own (never its noise), and the largest residual over all of them."""
    from dftc.analysis import fdi
    from dftc.studies.reproduce import fault_free_runs
    sc = realistic().replace({"run": 2 ** 32 - 2, "fdi.arm_after": 0.05})
    twins = fault_free_runs(sc)
    assert sc.fdi["calibration_runs"] == 5 and [t.run for t in twins] == [2 ** 32 - 1, 0, 1, 2, 3]
    assert all(t.seed == sc.seed and not t.faults for t in twins)
    assert [t.name for t in twins] == [f"{sc.name}_nofault"] + [f"{sc.name}_nofault{k}" for k in range(2, 6)]
    built = [sim.build(t) for t in twins]
    for b in built[1:]:         # the same arm: model, plant and hardware rows
        assert np.array_equal(b.params, built[0].params) and np.array_equal(b.hw, built[0].hw)
    traces = batch.simulate_many([sc, *twins], threads=2)
    run, free = traces[0], traces[1:]
    noise = [t.tau_s_sensed - t.tau_s for t in traces]
    for k in range(len(noise)):
        for m in range(k):
            assert not np.array_equal(noise[k], noise[m])
    each = np.array([fdi.thresholds(t, sc.fdi) for t in free])
    rep = fdi.report(run, free, sc.fdi)
    assert rep["calibration_runs"] == 5 and np.array_equal(rep["thresholds"], each.max(axis=0))
    assert len({tuple(row) for row in each}) == 5      # five realisations, five thresholds
