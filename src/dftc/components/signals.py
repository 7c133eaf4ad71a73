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
