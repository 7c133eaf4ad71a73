"""The compiled loop's inputs, grouped by what they describe (one record each).

``run_loop(arm, model, faults, traj, modules, grid, record)`` runs one scenario (a batch runs it
once per scenario, on threads: engine/batch.py). Each record is a named tuple, so the compiled
code reads ``arm.friction`` where it used to take a 25th positional argument.
"""
from __future__ import annotations

from collections import namedtuple

# read by compiled code: the fields' order is the records' layout

# the plant, the truth: Plant.compiled() (closed form, chain arrays or None), its workspace, its
# friction table, its local split of Eq (2) (n, 4), and the payload pick-up (pickup[0] < 0: none)
Arm = namedtuple("Arm", ("cf", "chain", "work", "friction", "local", "pickup"))
# the modules' nominal model of the arm, which the centralized unit uses (engine/central.py)
Model = namedtuple("Model", ("cf", "chain", "friction"))
# one row per joint module: parameters, state, the RBF layouts, sensors and actuators, noise key
Modules = namedtuple("Modules", ("params", "states", "networks", "hardware", "key"))
# the time grid and the start: initial state, plant step, steps, steps per sample, samples per
# recorded sample, the divergence limit
Grid = namedtuple("Grid", ("q0", "dq0", "dt", "n_steps", "ctrl_every", "rec_every", "div_limit"))
# where the recorded samples go: times (N,) and signals (19, N, n)
Record = namedtuple("Record", ("t", "signals"))
# what a joint module reads at a sample (engine/joint.py): its measured position and velocity, its
# reference and two derivatives, its sensed output torque, what the centralized unit hands its
# observer and its controller, and the commands its lagging measurement pairs with
JointInputs = namedtuple("JointInputs", ("q", "dq", "qd", "dqd", "ddqd", "tau_s", "fa_given", "u_given", "u_then",
                                         "u_next"))
