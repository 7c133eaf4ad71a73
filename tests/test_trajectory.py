"""The reference trajectory: the paper's Eqs (65)/(66), and exact derivatives (Assumption 2).

The recorded q_d of the two paper runs is checked against the same printed expressions in
tests/test_paper_runs.py.
"""
import math

import numpy as np
import pytest

from dftc.io import scenario
from dftc.engine import sim
from dftc.engine.trajectory import pack, reference

# Eqs (65) and (66) as printed: q_id(t)
PRINTED = {
    "paper_config_a": (lambda t: 0.5 * math.cos(t) + 0.2 * math.sin(3 * t),
                       lambda t: 0.3 * math.cos(3 * t) - 0.5 * math.sin(2 * t)),
    "paper_config_b": (lambda t: 0.1 * math.cos(4 * t) + 0.2 * math.sin(3 * t),
                       lambda t: 0.2 * math.cos(3 * t) + 0.3 * math.sin(2 * t),
                       lambda t: 0.3 * math.cos(2 * t) + 0.1 * math.sin(t),
                       lambda t: 0.2 * math.sin(t) + 0.1 * math.cos(3 * t)),
}
TIMES = np.concatenate([np.linspace(0.0, 20.0, 401), [0.05, 6.0, 5.0, 19.9999]])


@pytest.mark.parametrize("name", sorted(PRINTED))
def test_shipped_paper_trajectories_are_eq65_and_eq66(name):
    traj = sim.build(scenario.shipped(name)).trajectory
    for i, qd in enumerate(PRINTED[name]):
        for t in TIMES:
            assert reference(*traj, i, t)[0] == pytest.approx(qd(t), rel=0, abs=1e-14), (i, t)


def analytic(spec: dict, t: float) -> tuple[float, float, float]:
    """q, dq, ddq of offset + sum a cos(w t) + sum b sin(w t), differentiated by hand."""
    q = spec.get("offset", 0.0)
    dq = ddq = 0.0
    for a, w in spec.get("cos", []):
        q += a * math.cos(w * t)
        dq += -a * w * math.sin(w * t)
        ddq += -a * w * w * math.cos(w * t)
    for b, w in spec.get("sin", []):
        q += b * math.sin(w * t)
        dq += b * w * math.cos(w * t)
        ddq += -b * w * w * math.sin(w * t)
    return q, dq, ddq


SPECS = [
    {"offset": 0.25, "cos": [[0.5, 1.0], [-0.2, 2.5]], "sin": [[0.2, 3.0]]},
    {"cos": [[0.3, 3.0]], "sin": [[-0.5, 2.0], [0.05, 7.0], [0.1, 0.0]]},
    {"offset": -0.4},
    {"sin": [[0.7, 1.3]]},
]


def test_reference_equals_the_analytic_derivatives():
    traj = pack(SPECS)
    for t in (0.0, 0.3, 1.7, 6.0, 13.25):
        for i, spec in enumerate(SPECS):
            np.testing.assert_allclose(reference(*traj, i, t), analytic(spec, t), rtol=1e-12, atol=1e-13,
                                       err_msg=f"joint {i}, t = {t}")


@pytest.mark.parametrize("name", sorted(PRINTED))
def test_velocity_and_acceleration_by_finite_differences(name):
    """Central differences of q_d and dq_d (h = 1e-4 s: truncation ~ h^2 |q'''| / 6 < 1e-7)."""
    traj = sim.build(scenario.shipped(name)).trajectory
    h = 1e-4
    for i in range(len(PRINTED[name])):
        for t in (0.5, 2.0, 7.3, 15.0):
            q_m, dq_m, _ = reference(*traj, i, t - h)
            q_p, dq_p, _ = reference(*traj, i, t + h)
            _, dq, ddq = reference(*traj, i, t)
            assert dq == pytest.approx((q_p - q_m) / (2 * h), abs=1e-7)
            assert ddq == pytest.approx((dq_p - dq_m) / (2 * h), abs=1e-7)
            q_d = PRINTED[name][i]
            assert dq == pytest.approx((q_d(t + h) - q_d(t - h)) / (2 * h), abs=1e-7)
