"""What the robustness study runs: its variants, gains, sweeps and diagnosis cases, and ``Plan``.

The studies themselves are described in robustness.py; the document (robustness_doc.py) and the
figure (studies/robustness_plot.py) read these names from here.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dftc.studies.evaluation_cases import LIBRARY
from dftc.io.scenario import OBSERVER_LEVELS, PAPER, Scenario

COMMAND = "make robustness"
CONTROL_PERIOD = 1e-3          # s: the preset's 1 kHz, written over the paper files' 1e-4
BASES = (*PAPER, *LIBRARY)
CONTROLLERS = ("dftc", "dftc_nocomp", "pid", "smc", "computed_torque")
LEVELS = OBSERVER_LEVELS
# The practical regime's DFTC gains (regimes.PRACTICAL, with the files' k2 = 200) diverge at a 1 kHz
# control period with one sample of sensor delay: a sampled loop in which the coupled arm's M^-1_ii is
# about 4 x the module's nominal 1 / M_ii, so the gains chosen for the continuous-time ideal loop are
# too stiff for it (study "practical_as_is" measures it). These gains hold; every dftc variant uses them.
STUDY_GAINS = {"controller.k2": 20.0, "controller.mu": 20.0, "controller.rho2": 2.0, "controller.eta_g": 0.0}
# every learning rate of the RBF networks (observer Eqs 42-43, controller Eqs 55-57) at zero
ADAPTATION_OFF = {"observer.eta_f": 0.0, "observer.eta_g": 0.0, "observer.eta_p": 0.0,
                  "controller.eta_f": 0.0, "controller.eta_g": 0.0, "controller.eta_p": 0.0}
FALSE_ALARM_BASE = "paper_config_a"
FALSE_ALARM_HOURS = 1.0        # of monitored fault-free operation per observer level, at least
SWEEP_BASE = "paper_config_a"
NOISE_POINTS = (0.0, *(float(f"{x:.3g}") for x in np.geomspace(0.005, 2.0, 5)))    # N m RMS
MISMATCH_POINTS = (0.0, 0.5, 1.0, 2.0, 3.0)    # x the preset's spreads and payload
MISMATCH_KEYS = ("mass_spread", "inertia_spread", "rotor_inertia_spread", "com_spread", "friction_spread",
                 "payload_mass")
RELATIVE_SPREADS = ("mass_spread", "inertia_spread", "rotor_inertia_spread", "friction_spread")
SPREAD_CAP = 0.85              # a relative spread stays below the schema's 0.9 (model value >= 15 % of true)
DIAGNOSIS_SHARE = 0.5          # a variant diverging in at least this share of its seeds is diagnosed
DIAGNOSIS_BASES = PAPER
# one part of the preset removed at a time (the rest of the preset stays)
DIAGNOSIS_CASES = {
    "as the preset": {},
    "exact position and velocity": {"sensors.position_resolution": 0.0, "sensors.velocity": "measured",
                                    "sensors.velocity_cutoff": 0.0},
    "no sensor delay": {"sensors.delay": 0},
    "ideal actuator": {"actuators.bandwidth": 0.0},
    "exact friction model": {"uncertainty.friction_spread": 0.0, "uncertainty.stribeck": 0.0},
    "exact link and rotor model": {f"uncertainty.{k}": 0.0 for k in ("mass_spread", "inertia_spread",
                                                                     "rotor_inertia_spread", "com_spread")},
    "no payload": {"uncertainty.payload_mass": 0.0},
}
# the control rows: every part above removed together (the torque sensor's noise, resolution and bias
# stay), and the preset off (the same 1 kHz rate and gains)
DIAGNOSIS_CASES["every part removed"] = {k: v for case in list(DIAGNOSIS_CASES.values()) for k, v in case.items()}
DIAGNOSIS_CASES["preset off"] = {"preset": "ideal"}
# study "tuned": the shipped tuned gains (studies/tuned_gains.py) against the study gains on the arms
# that have them, at every built-in observer level, on seeds no tune saw (the tunes trained on 1 and 2)
TUNED_BASES = PAPER
TUNED_LEVELS = ("local", "torque_sensor", "model_based", "momentum", "truth")
TUNED_SEED_FROM = 21
GAINS = ("study", "tuned")
# study "false_alarm_tuned": the tuned dftc's fault-free hour on these (arm, levels): every level on the
# verdict's false-alarm arm, and the torque-sensor level, the goal's, on B
TUNED_FALSE_ALARM = {"paper_config_a": TUNED_LEVELS, "paper_config_b": ("torque_sensor",)}
RECORD_BUDGET_MB = 512         # record buffers of one simulate_many call


@dataclass(frozen=True)
class Plan:
    """What one robustness() call runs. The defaults are the study; tests shorten it."""

    seeds: int = 20
    bases: tuple = BASES
    controllers: tuple = CONTROLLERS
    duration: float | None = None        # s; None: the scenarios' own (onsets move to ONSET_SHARE of it)
    divergence_seeds: int = 5
    false_alarm_runs: int | None = None  # per level; None: enough for FALSE_ALARM_HOURS
    sweep_seeds: int = 8
    diagnosis_seeds: int = 3
    noise: tuple = NOISE_POINTS
    mismatch: tuple = MISMATCH_POINTS
    diagnose: bool = True
    tuned_seeds: int = 5                 # study "tuned": seeds TUNED_SEED_FROM on (0: no such study)
    tuned: str | None = None             # the tuned files' folder; None: the shipped ones
    tuned_false_alarm_runs: int | None = None   # per (arm, level); None: enough for FALSE_ALARM_HOURS


ONSET_SHARE = 0.5     # with Plan.duration, every fault starts at most at this share of the run


@dataclass(frozen=True)
class Entry:
    """One judged run: what the rows say about it (labels), the run, and its calibration runs."""

    labels: dict
    run: Scenario
    calibration: tuple = field(default=())
