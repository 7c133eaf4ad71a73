"""What a joint module hands each of its components at a sample: its own signals and RBF bases."""
from __future__ import annotations

# read by compiled code: the fields' order is the records' layout

from collections import namedtuple

# the joint's own signals of this sample (engine/joint.py builds it)
JointSignals = namedtuple("JointSignals", (
    "q", "dq",            # the measured position [rad] and velocity [rad/s] of this joint
    "qd", "dqd", "ddqd",  # its reference and the reference's first two derivatives
    "tau_s",              # its sensed output torque [N m] (NaN where no observer reads it)
    "given",              # what the centralized unit hands it (declare.FAULT_CENTRES or computed torque; else 0)
    "u_last",             # the torque command held while this sample's measurement was taken
    "fa_last",            # the module's fault estimate of the last sample
    "fa_hat",             # the fault estimate of this sample (NaN while the observer runs)
    "f_nom",              # the nominal f_i(q_i, dq_i) of Eq (5) (local_model.f_nominal)
))

# the module's RBF networks at this sample: f and g evaluated at (q_i, dq_i), work rows for the
# p networks (evaluated by who uses them) and their centres and widths
Bases = namedtuple("Bases", ("sig_f", "sig_g", "sig_po", "cpo", "bpo", "sig_pc", "cpc", "bpc"))

_DOCS = {
    JointSignals: {
        "q": "the joint's measured position [rad] (its position sensor, after the preset's delay and quantisation)",
        "dq": "the joint's measured velocity [rad/s]",
        "qd": "the reference position q_d [rad] of this sample (the scenario's [[trajectory]])",
        "dqd": "the reference velocity [rad/s]",
        "ddqd": "the reference acceleration [rad/s^2]",
        "tau_s": "the sensed output torque [N m] of the joint's torque sensor; NaN where no observer reads it",
        "given": "what the centralized unit hands this module: a centralized observer's fault estimate "
                 "(declare.FAULT_CENTRES) or computed torque's command [N m]; 0 otherwise",
        "u_last": "the torque command [N m] held while this sample's measurement was taken (the last sample's)",
        "fa_last": "the module's fault estimate [N m] of the last sample",
        "fa_hat": "the fault estimate [N m] of this sample, for the controller (NaN while the observer runs)",
        "f_nom": "the nominal f_i(q_i, dq_i) of Eq (5) [N m] (local_model.f_nominal): the module's model of "
                 "its joint's friction and gravity",
    },
    Bases: {
        "sig_f": "the f network's Gaussian bases at (q_i, dq_i) (networks.f: node k = a n_dq + b of its q and dq axes)",
        "sig_g": "the g network's bases at q_i (networks.g)",
        "sig_po": "work row for the observer's p network's bases (evaluated by the observer that uses it)",
        "cpo": "the observer's p network's centres, (K, inputs) (networks.p_observer)",
        "bpo": "the observer's p network's 1 / (2 width^2) per input (components/rbf.py rbf_eval)",
        "sig_pc": "work row for the controller's p network's bases (evaluated by the controller that uses it)",
        "cpc": "the controller's p network's centres, (K, inputs) (networks.p_controller)",
        "bpc": "the controller's p network's 1 / (2 width^2) per input",
    },
}
for _record, _fields in _DOCS.items():
    for _name, _doc in _fields.items():
        getattr(_record, _name).__doc__ = _doc
JointSignals.__doc__ = ("The joint's own signals at a sample, as a module's components receive them "
                        "(``s`` of a step; engine/joint.py builds it). Read them by name: ``s.q``, ``s.dqd``.")
Bases.__doc__ = ("The module's RBF networks at a sample (``b`` of a step): the f and g networks' bases at the "
                 "joint's state, and the p networks' work rows, centres and widths.")
