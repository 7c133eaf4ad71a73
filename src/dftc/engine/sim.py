"""Run one scenario: build it (engine/build.py), run the compiled loop, return its Trace."""
from __future__ import annotations

from dftc.engine import layout as L  # noqa: F401  (sim.L: the row columns, for callers of build)
from dftc.engine.build import (  # noqa: F401  (the build step, re-exported)
    Built, build, component_values, engine_kind, initial_states, joint_params, make_trace, module_header,
    networks_of, record_buffers, record_every, stop_message)
from dftc.engine.batch import simulate_many
from dftc.io.scenario import Scenario
from dftc.io.trace import Trace


def simulate(sc: Scenario, watch=None) -> Trace:
    """Run one scenario to the end (or to divergence) and return what it recorded and tallied
    (``watch``: engine/watch.py, how it is judged beyond its own faults).

    It is a batch of one on one thread (engine/batch.py): the same compiled kernel serves single
    runs and batches, so each kind of arm compiles once."""
    return simulate_many([sc], threads=1, watch=[watch])[0]
