"""benchmarks/bench_parts.py: the floor's transcendental counts, derived from the math of each part
(parts_floor.py), equal the calls the timed code makes (parts_calls.py).

Nothing here compiles the loop: the parts run as pure Python (a process with NUMBA_DISABLE_JIT=1,
numpy and math counting) on synthetic signals (each arm on its reference, bounded commands),
SAMPLES samples after the faults' onset."""
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from bench_parts import ARMS  # noqa: E402
from parts_calls import mismatches, pure_calls  # noqa: E402
from parts_cases import ONSET, arm_scenario  # noqa: E402
from parts_floor import PRICED, aba_count, floor_ns, libm_ns  # noqa: E402

SAMPLES = 3


def synthetic(name):
    """SAMPLES control samples from the faults' onset: the arm on its reference, commands and
    estimates of a few N m."""
    from dftc.engine.trajectory import pack, reference
    sc = arm_scenario(name, duration=1.0)
    traj, n, Ts = pack(sc.trajectory), sc.n_joints, sc.simulation["control_period"]
    t = ONSET + Ts * np.arange(SAMPLES)
    ref = np.array([[reference.py_func(*traj, i, tk) for i in range(n)] for tk in t])
    rng = np.random.default_rng(3)
    u = rng.uniform(-5.0, 5.0, (SAMPLES, n))
    return {"t": t, "q": ref[:, :, 0].copy(), "dq": ref[:, :, 1].copy(), "u": u, "held": u.copy(),
            "fa_hat": rng.uniform(-1.0, 1.0, (SAMPLES, n)), "tau": u + 1.0, "ref": ref}


@pytest.fixture(scope="module")
def answer():
    return {a["arm"]: a for a in pure_calls([(name, 1.0, synthetic(name), SAMPLES) for name in ARMS])}


def _calls(arm, name, joint=None):
    """The calls one sample of a part makes."""
    p = next(p for p in arm["parts"] if p["name"] == name and p["joint"] == joint)
    return Counter({k: v // SAMPLES for k, v in p["calls"].items()})


def test_analytic_counts_equal_the_calls_of_every_part(answer):
    assert mismatches(list(answer.values())) == []
    for name, arm in answer.items():
        n = arm_scenario(name, duration=1.0).n_joints
        assert len(arm["parts"]) == 7 + 5 * n
        assert all(p["samples"] == SAMPLES and p["counts"] is not None for p in arm["parts"])   # faults too


def test_the_calls_of_configuration_a(answer):
    """By hand: the closed form's sin q1, sin q2, cos q2, sin(q1 + q2) and each joint's sin(w q) +
    tanh(dq / v_c) per stage; two sinusoids per joint's reference; the 5 x 5 grid of f by
    separability (g is its q axis), 5 nodes in each p network; Box-Muller for each torque sensor."""
    a = answer["paper_config_a"]
    assert _calls(a, "plant_stage") == Counter(sin=5, cos=1, tanh=2)
    assert _calls(a, "faults") == Counter()                          # the constant 8 N m
    assert _calls(a, "references") == Counter(sin=4, cos=4)
    assert _calls(a, "rbf", 0) == Counter(exp=10)
    assert _calls(a, "observer_local+", 1) == Counter(exp=15, sin=2, cos=1, tanh=1)
    assert _calls(a, "joint_step", 0) == Counter(exp=20, sin=2, cos=1, tanh=1)
    assert _calls(a, "recording") == Counter(sin=2, cos=2)
    assert _calls(a, "sensors_realistic") == Counter(log=2, sqrt=2, cos=2)
    assert _calls(a, "integrator") == Counter()


def test_a_chain_stage_calls_one_sine_cosine_pair_per_joint(answer):
    """The articulated-body algorithm's only transcendentals are each joint's rotation; the
    fault expressions of B and of the 6-DOF arm one sine each."""
    for name, n in (("paper_config_b", 4), ("modular_6dof", 6)):
        arm = answer[name]
        assert _calls(arm, "plant_stage") - _calls(arm, "friction") == Counter(sin=n, cos=n)
        assert _calls(arm, "faults") == Counter(sin=1)
    assert aba_count(6)["div"] == 6
    assert aba_count(7) - aba_count(6) == aba_count(3) - aba_count(2)      # O(n)


def test_argument_pools_pair_each_sine_with_its_cosine(answer):
    """The floor prices a sine and a cosine of one argument as one sincos call: the arguments the
    parts give both are exactly the analytic sincos pairs, the rest single sines and cosines."""
    for arm in answer.values():
        parts = [p for p in arm["parts"] if not p["name"].endswith("+")]
        for name in ("sincos", "sin", "cos", "exp", "tanh", "log"):
            want = sum(p["counts"].get(name, 0) * SAMPLES for p in parts)
            assert len(arm["pools"].get(name, ())) == want, (arm["arm"], name)


def test_the_floor_prices_calls_and_fused_multiply_adds():
    ops = {k: 1.0 for k in PRICED} | {"div": 10.0, "fma": 0.5}
    c = Counter(sincos=1, sin=2, exp=1, mul=7, add=3, div=1)
    assert floor_ns(c, ops) == pytest.approx(4 + 10 + 3.5)
    assert libm_ns(c, ops) == pytest.approx(4)                  # the transcendental calls' share alone
    assert floor_ns(None, ops) is None and libm_ns(None, ops) is None
