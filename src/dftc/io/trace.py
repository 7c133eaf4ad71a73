"""Trace: what one run recorded, as arrays, plus how it ended."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

# arrays of shape (N, n_joints), in this order in trace.npz
SIGNALS = ("q", "q_d", "dq", "u", "f_a", "f_a_hat", "coupling",
           "x1_hat", "x2_hat", "delta_hat", "g_hat_o", "e2", "s_p", "s_v",
           "q_sensed", "dq_sensed", "tau_s", "tau_s_sensed", "u_actuator")


@dataclass
class Trace:
    """Recorded signals at the controller samples (every ``record_every``-th one), and what the
    loop tallied at every one (``tally``, engine/tally.py: the metrics of analysis/ read it).

    t (N,) [s]; q, q_d [rad]; dq [rad/s]; u, f_a, f_a_hat, coupling (Z_i of Eq 2) [N m];
    x1_hat, x2_hat, delta_hat, g_hat_o, e2: observer states; s_p, s_v: sliding variables;
    q_sensed, dq_sensed, tau_s_sensed: what each module read at the sample (its sensors, after
    their delay); tau_s: the true output torque (NaN where no module reads a torque sensor);
    u_actuator: what the healthy actuator delivers for the command u (f_a, the fault's torque,
    is the delivered torque minus u_actuator; both equal u in an ideal actuator).
    """

    scenario: str
    dt: float
    control_period: float
    record_period: float
    duration: float
    fault_joints: list[int]          # 1-based
    fault_onsets: list[float]
    t: np.ndarray
    signals: dict[str, np.ndarray]
    completed: bool = True
    message: str = ""
    wall_time_s: float = 0.0
    steps: int = 0
    tally: dict[str, np.ndarray] | None = None    # what the loop tallied at every control sample (engine/tally.py)

    def __getattr__(self, name):
        sig = self.__dict__.get("signals")
        if sig is not None and name in sig:
            return sig[name]
        raise AttributeError(name)

    @property
    def n_joints(self) -> int:
        return self.signals["q"].shape[1]

    def save(self, path: str | Path) -> None:
        meta = dict(scenario=self.scenario, dt=self.dt, control_period=self.control_period,
                    record_period=self.record_period, duration=self.duration,
                    fault_joints=np.array(self.fault_joints, dtype=np.int64),
                    fault_onsets=np.array(self.fault_onsets, dtype=float),
                    completed=self.completed, message=self.message)
        tally = {f"tally_{k}": v for k, v in (self.tally or {}).items()}
        np.savez_compressed(path, t=self.t, **self.signals, **meta, **tally)

    @classmethod
    def load(cls, path: str | Path) -> "Trace":
        with np.load(path, allow_pickle=False) as z:
            return cls(scenario=str(z["scenario"]), dt=float(z["dt"]),
                       control_period=float(z["control_period"]), record_period=float(z["record_period"]),
                       duration=float(z["duration"]), fault_joints=[int(j) for j in z["fault_joints"]],
                       fault_onsets=[float(o) for o in z["fault_onsets"]], t=z["t"],
                       signals={k: z[k] for k in SIGNALS}, completed=bool(z["completed"]),
                       message=str(z["message"]),
                       tally={k[6:]: z[k] for k in z.files if k.startswith("tally_")} or None)
