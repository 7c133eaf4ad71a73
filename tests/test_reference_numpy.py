"""benchmarks/reference_numpy.py, the Python + numpy reference of configuration A's closed loop,
against the compiled engine."""
import sys
from pathlib import Path

import numpy as np

from dftc.io import scenario
from dftc.engine import sim

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import reference_numpy as RN  # noqa: E402


def test_numpy_reference_matches_the_compiled_engine():
    # Configuration A, 0.05 s (500 samples of 1e-4 s), the fault onset moved to 0.02 s.
    # Measured: q 0.0, dq 1.6e-15, u 1.3e-15 relative to max |u| (vectorized sums, BLAS dots,
    # numpy's exp/sin/tanh and LAPACK's solve round differently from the engine's scalar code;
    # the difference stays at rounding level over the whole window, the switching included).
    raw = scenario.shipped("paper_config_a").to_dict()
    raw["faults"][0]["onset"] = 0.02
    raw["simulation"]["duration"] = 0.05
    sc = scenario.from_dict(raw)
    t, q, dq, u = RN.NumpyReferenceLoop(sc).run_rk4()
    tr = sim.simulate(sc)
    assert q.shape == dq.shape == u.shape == tr.q.shape == (500, 2)
    assert np.any(tr.f_a[:, 0] == 8.0) and np.any(tr.f_a[:, 0] == 0.0)   # fault inside the window
    np.testing.assert_array_equal(t, tr.t)
    assert np.max(np.abs(q - tr.q)) <= 1e-9
    assert np.max(np.abs(dq - tr.dq)) <= 1e-9
    assert np.max(np.abs(u - tr.u)) <= 1e-9 * np.max(np.abs(tr.u))
