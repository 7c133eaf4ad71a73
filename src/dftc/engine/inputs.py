"""The compiled loop's inputs, grouped by what they describe (one record each), and
``run_inputs``, which makes them (and so the types the loop is compiled for) from a built scenario.

``run_loop(arm, model, faults, traj, modules, grid, record, tally)`` runs one scenario (a batch
runs it once per scenario, on threads: engine/batch.py). Each record is a named tuple, so the compiled
code reads ``arm.friction`` where it used to take a 25th positional argument.
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np

from dftc.robot.plant import local_array

# read by compiled code: the fields' order is the records' layout

# the plant, the truth: Plant.compiled() (closed form, chain arrays or None), its workspace, its
# friction table, its local split of Eq (2) (n, 4), and the payload pick-up (pickup[0] < 0: none)
Arm = namedtuple("Arm", ("cf", "chain", "work", "friction", "local", "pickup"))
# the modules' nominal model of the arm, which the centralized unit uses (engine/central.py)
Model = namedtuple("Model", ("cf", "chain", "friction"))
# one row per joint module: parameters, state, the RBF layouts, sensors and actuators, noise key
# and the user components' slots (engine/slots.py Slots)
Modules = namedtuple("Modules", ("params", "states", "networks", "hardware", "key", "slots"))
# the time grid and the start: initial state, plant step, steps, steps per sample, samples per
# recorded sample, the divergence limit
Grid = namedtuple("Grid", ("q0", "dq0", "dt", "n_steps", "ctrl_every", "rec_every", "div_limit"))
# where the recorded samples go: times (N,) and signals (19, N, n)
Record = namedtuple("Record", ("t", "signals"))
# what the loop tallies at every control sample (engine/tally.py, made by engine/watch.py): the
# breakpoints, each joint's own onset, the spec, sets of thresholds; then what it fills
Tally = namedtuple("Tally", ("breaks", "onsets", "spec", "thresholds", "segments", "joints", "alarms", "run"))
# what a joint module reads at a sample (engine/joint.py): its measured position and velocity, its
# reference and two derivatives, its sensed output torque, what the centralized unit hands its
# observer and its controller, and the commands its lagging measurement pairs with
JointInputs = namedtuple("JointInputs", ("q", "dq", "qd", "dqd", "ddqd", "tau_s", "fa_given", "u_given", "u_then",
                                         "u_next"))


def _own(compiled: tuple) -> tuple:
    """A Plant.compiled() tuple with the run's own copy of the chain arrays (a pick-up writes them)."""
    cf, chain = compiled
    return cf, None if chain is None else tuple(np.array(a) for a in chain)


def run_inputs(made, b, states, every: int, rec_t, rec, tally, n_steps: int | None = None) -> tuple:
    """The records ``run_loop`` takes for built scenario ``b`` (engine/build.py Built) with the
    modules' initial ``states``, recording into ``rec_t``, ``rec`` and tallying into ``tally``
    (engine/watch.py), for the compiled loops ``made`` (engine/generate.py Loops: the user
    components' slots); ``n_steps`` None: the scenario's own. Every array is this run's own or
    read-only: the loop borrows them."""
    cf, chain = _own(b.plant.compiled())
    mcf, mchain = _own(b.model.compiled())
    dt = b.scenario.simulation["dt"]
    return (Arm(cf, chain, b.plant.workspace(), np.array(b.plant.friction), local_array(b.local), b.pickup.copy()),
            Model(mcf, mchain, np.array(b.model.friction)), b.faults.compiled(dt, made.fault_slots), b.trajectory,
            Modules(b.params, states, b.networks.arrays(), b.hw, b.key, made.slots(b.networks.sizes)),
            Grid(_vector(b.q0), _vector(b.dq0), float(dt), int(b.n_steps if n_steps is None else n_steps),
                 int(b.ctrl_every), int(every), float(b.scenario.simulation["divergence_limit"])),
            Record(rec_t, rec), tally)


def _vector(x) -> np.ndarray:
    """A contiguous float vector: one type for the compiled loop whether the initial state was
    given or taken from the reference (a slice), so that both use one compiled version."""
    return np.ascontiguousarray(x, dtype=np.float64)
