"""Trace: what one run recorded, as arrays, plus how it ended."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

# arrays of shape (N, n_joints), in this order in trace.npz
SIGNALS = ("q", "q_d", "dq", "u", "f_a", "f_a_hat", "coupling",
           "x1_hat", "x2_hat", "delta_hat", "g_hat_o", "e2", "s_p", "s_v",
           "q_sensed", "dq_sensed", "tau_s", "tau_s_sensed", "u_actuator")
UNITS = {"q": "rad", "q_d": "rad", "dq": "rad/s", "u": "N m", "f_a": "N m", "f_a_hat": "N m", "coupling": "N m",
         "q_sensed": "rad", "dq_sensed": "rad/s", "tau_s": "N m", "tau_s_sensed": "N m", "u_actuator": "N m"}


@dataclass(repr=False)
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
    scenario_toml: str = ""         # the Scenario it ran, as TOML, when read from trace.npz
    ran: object = field(default=None, compare=False)   # the Scenario it ran (engine/build.py make_trace)

    def __getattr__(self, name):        # a signal beyond SIGNALS (each of those is a property)
        sig = self.__dict__.get("signals")
        if sig is not None and name in sig:
            return sig[name]
        raise AttributeError(f"Trace has no attribute or signal {name!r}")

    def __dir__(self):
        return sorted(set(super().__dir__()) | set(self.__dict__.get("signals") or ()))

    def __repr__(self) -> str:
        end = f"{float(self.t[-1]):g}" if len(self.t) else "0"
        state = "completed" if self.completed else "diverged"
        return (f"<Trace {self.scenario!r}: {end} of {self.duration:g} s, {self.n_joints} joints, {state}, "
                f"{len(self.t)} samples of {', '.join(self.signals)}>")

    @property
    def n_joints(self) -> int:
        return self.signals["q"].shape[1]

    def columns(self) -> dict[str, np.ndarray]:
        """Every signal of every joint as one column, ``"q[1]"`` the angle of joint 1 (joints 1-based)."""
        return {f"{name}[{j + 1}]": np.asarray(x)[:, j] for name, x in self.signals.items()
                for j in range(np.shape(x)[1])}

    def to_dataframe(self):
        """A pandas DataFrame: index ``t`` [s], one column per signal and joint (``q[1]``, ``f_a_hat[2]``, ...)."""
        import pandas as pd
        return pd.DataFrame(self.columns(), index=pd.Index(np.asarray(self.t), name="t"))

    def scenario_text(self) -> str:
        """The Scenario it ran, as TOML (Scenario.to_toml; "" where that is not known)."""
        return self.scenario_toml or (self.ran.to_toml() if self.ran is not None else "")

    def metadata(self) -> dict:
        """What the run was, beside its samples: scenario name, time grid, faults, how it ended, its scenario."""
        return {"scenario": self.scenario, "dt": self.dt, "control_period": self.control_period,
                "record_period": self.record_period, "duration": self.duration,
                "fault_joints": list(self.fault_joints), "fault_onsets": list(self.fault_onsets),
                "completed": bool(self.completed), "message": self.message, "scenario_toml": self.scenario_text()}

    def save(self, path: str | Path) -> None:
        meta = dict(scenario=self.scenario, dt=self.dt, control_period=self.control_period,
                    record_period=self.record_period, duration=self.duration,
                    fault_joints=np.array(self.fault_joints, dtype=np.int64),
                    fault_onsets=np.array(self.fault_onsets, dtype=float),
                    completed=self.completed, message=self.message, scenario_toml=self.scenario_text())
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
                       scenario_toml=str(z["scenario_toml"]) if "scenario_toml" in z.files else "",
                       tally={k[6:]: z[k] for k in z.files if k.startswith("tally_")} or None)


def _signal(name: str) -> property:
    def get(self):
        try:
            return self.signals[name]
        except KeyError:
            raise AttributeError(f"this trace did not record {name!r}") from None
    unit = f" [{UNITS[name]}]" if name in UNITS else ""
    return property(get, doc=f"``signals[{name!r}]``, shape (N, n_joints){unit}.")


for _name in SIGNALS:
    setattr(Trace, _name, _signal(_name))
