"""``dftc robustness``: the scheme measured under the realistic preset, over many seeds.

Every run is a scenario under ``preset = "realistic"`` (docs/REALISM.md) with the 1 kHz control
period written explicitly (the paper files write 1e-4 s), dt unchanged. Studies (``Plan``):

* ``main``: the paper's two faults and the library's, each observer level x the DFTC controllers
  (dftc, dftc_nocomp: regime practical with STUDY_GAINS) and the baselines (pid, smc,
  computed_torque), seeds 1..``seeds``;
* ``practical_as_is``: dftc with the practical regime's gains unchanged (how many runs diverge);
* ``false_alarm``: fault-free runs of paper_config_a, dftc, per observer level, enough of them for
  FALSE_ALARM_HOURS of monitored operation: the main study's seeds, several noise realisations each,
  every one judged by its seed's calibration runs (``false_alarm_plan``);
* ``adaptation``: dftc, local observer, the paper's configurations, the RBF networks' learning on
  and off (ADAPTATION_OFF);
* ``noise_sweep`` / ``mismatch_sweep``: dftc on paper_config_a as the torque sensor's noise grows
  and as the model's spreads grow;
* ``diagnosis``: on the paper's configurations, dftc at every observer level and every variant that
  diverges in most seeds, with one part of the preset removed at a time (what limits it).

Each judged run with a fault is judged by FDI (analysis/fdi.py) against the thresholds of its own
``fdi.calibration_runs`` fault-free runs (reproduce.fault_free_runs: the run's seed, run numbers
1..5, never the run's own noise). Identical runs (the scenario's every field but its name and
description) are simulated once: the calibration runs of the four configuration-A scenarios are
shared, and a sweep point at the preset's value is the main study's run.

Per run (``measure``): ``nrmse`` the faulty joint's fault_estimate_nrmse of analysis/metrics.py (RMS(f̂ − f) /
RMS(f) over its post window [onset + 1 s, end]); ``tracking_faulty`` RMS(q_d − q) of the faulty
joint from its onset to the end, ``tracking_worst`` the largest of that over the joints, each from
the first onset (``tracking_after``); ``detection_delay``, ``isolated_joint``, ``false_alarms``
(fdi.detect); ``completed`` (the run did not diverge). The faulty joint is the joint of the first
fault.
"""
from __future__ import annotations

import hashlib
import json
import math
import platform
import resource
import time
from collections import defaultdict
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from scipy.stats import chi2

from dftc.analysis import fdi
from dftc.io import realism
from dftc.io.atomic import write_text
from dftc.engine.batch import SHARED_SIMULATION, check_threads, simulate_many
from dftc.studies.evaluation import LIBRARY
from dftc.io.frozen import thaw
from dftc.io.machine import cpu_name
from dftc.analysis.metrics import joint_metrics, own_onsets, rms
from dftc.studies.regimes import variant
from dftc.studies.reproduce import fault_free_runs
from dftc.io.scenario import OBSERVER_LEVELS, PAPER, Scenario, ScenarioError, shipped
from dftc.io.schema import record_bytes, recording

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


ONSET_SHARE = 0.5     # with Plan.duration, every fault starts at most at this share of the run


@dataclass(frozen=True)
class Entry:
    """One judged run: what the rows say about it (labels), the run, and its calibration runs."""

    labels: dict
    run: Scenario
    calibration: tuple = field(default=())


# ----------------------------------------------------------------------------- scenarios

def realistic(name: str, plan: Plan = Plan()) -> Scenario:
    """The shipped scenario under the realistic preset with the 1 kHz control period."""
    sc = shipped(name).replace({"preset": "realistic", "simulation.control_period": CONTROL_PERIOD})
    if plan.duration is None:
        return sc
    changes = {"simulation.duration": plan.duration}
    for k, f in enumerate(sc.faults):
        changes[f"faults[{k}].onset"] = min(f["onset"], ONSET_SHARE * plan.duration)
    return sc.replace(changes)


def study_variant(base: Scenario, controller: str, observer: str, seed: int, gains: str = "study",
                  faults: bool = True, changes: dict | None = None) -> Scenario:
    """regimes.variant(base, controller, "practical", observer) with ``seed``, STUDY_GAINS on the dftc
    controllers (``gains = "practical"``: the regime as it is) and any further ``changes``."""
    v = variant(base, controller, "practical", observer, faults)
    more = {"seed": seed, **(changes or {})}
    if controller.startswith("dftc") and gains == "study":
        more.update(STUDY_GAINS)
    return v.replace(more)


def mismatch_changes(factor: float) -> dict:
    """The preset's spreads and payload times ``factor`` (relative spreads capped at SPREAD_CAP)."""
    base = realism.REALISTIC["uncertainty"]
    out = {}
    for k in MISMATCH_KEYS:
        x = base[k] * factor
        out[f"uncertainty.{k}"] = min(x, SPREAD_CAP) if k in RELATIVE_SPREADS else x
    return out


def run_key(sc: Scenario) -> str:
    """What makes two runs the same run: every field but the name and the description."""
    d = sc.to_dict()
    d.pop("name")
    d.pop("description", None)
    return json.dumps(d, sort_keys=True)


def _batch_group(sc: Scenario) -> str:
    """Runs that can share one simulate_many call (one arm, one time grid, one kind of model)."""
    return json.dumps([sc.robot, sc.n_joints, thaw(sc.networks), {k: sc.simulation[k] for k in SHARED_SIMULATION},
                       realism.is_ideal(sc.uncertainty, "uncertainty")], sort_keys=True)


def false_alarm_runs(sc: Scenario, hours: float = FALSE_ALARM_HOURS) -> int:
    """Fault-free runs of ``sc``'s length that together monitor at least ``hours`` (from fdi.arm_after on)."""
    per_run = sc.simulation["duration"] - sc.fdi["arm_after"]
    return math.ceil(hours * 3600.0 / per_run - 1e-9)


def false_alarm_plan(sc: Scenario, plan: Plan) -> list[tuple[int, list[int]]]:
    """(seed, run numbers) of the judged fault-free runs: the main study's seeds 1..``seeds``, each with
    enough noise realisations for ``plan.false_alarm_runs`` (default: FALSE_ALARM_HOURS) in all. The
    run numbers are 0 and those after the calibration runs (1..calibration_runs), so that every judged
    run is judged by the seed's calibration runs, the very thresholds of its faulty runs, and none of
    them is one of those."""
    total = plan.false_alarm_runs or false_alarm_runs(sc)
    k = sc.fdi["calibration_runs"]
    per_seed = math.ceil(total / plan.seeds)
    return [(s, [0, *range(k + 1, k + per_seed)]) for s in range(1, plan.seeds + 1)]


def _labels(study, scenario, controller, observer, seed, **more) -> dict:
    return {"study": study, "scenario": scenario, "controller": controller, "observer": observer, "seed": seed,
            "gains": "study" if controller.startswith("dftc") else "-", "adaptation": True, "case": None,
            "point": None, "run": 0, **more}


def plan_entries(plan: Plan = Plan()) -> list[Entry]:
    """Every judged run of the studies but the diagnosis (which depends on the main results)."""
    bases = {name: realistic(name, plan) for name in plan.bases}
    seeds = range(1, plan.seeds + 1)
    out: list[Entry] = []
    for name, base in bases.items():
        for controller in plan.controllers:
            for level in LEVELS:
                for s in seeds:
                    run = study_variant(base, controller, level, s)
                    out.append(Entry(_labels("main", name, controller, level, s), run, tuple(fault_free_runs(run))))
        for level in LEVELS:
            for s in range(1, plan.divergence_seeds + 1):
                run = study_variant(base, "dftc", level, s, gains="practical")
                out.append(Entry(_labels("practical_as_is", name, "dftc", level, s, gains="practical"), run))
    for name in (n for n in PAPER if n in bases):
        for s in seeds:
            on = study_variant(bases[name], "dftc", "local", s)
            off = study_variant(bases[name], "dftc", "local", s, changes=ADAPTATION_OFF)
            out.append(Entry(_labels("adaptation", name, "dftc", "local", s, adaptation=True), on))
            out.append(Entry(_labels("adaptation", name, "dftc", "local", s, adaptation=False), off))
    fa_base = bases.get(FALSE_ALARM_BASE) or realistic(FALSE_ALARM_BASE, plan)
    for level in LEVELS:
        for s, runs in false_alarm_plan(fa_base, plan):
            first = study_variant(fa_base, "dftc", level, s, faults=False)
            cal = tuple(fault_free_runs(first))       # the thresholds that judge the main study's runs
            for r in runs:
                out.append(Entry(_labels("false_alarm", FALSE_ALARM_BASE, "dftc", level, s, run=r),
                                 first.replace("run", r), cal))
    sweep_base = bases.get(SWEEP_BASE) or realistic(SWEEP_BASE, plan)
    for study, points, changes_of in (("noise_sweep", plan.noise, lambda x: {"sensors.torque_noise": x}),
                                      ("mismatch_sweep", plan.mismatch, mismatch_changes)):
        for x in points:
            for level in LEVELS:
                for s in range(1, plan.sweep_seeds + 1):
                    run = study_variant(sweep_base, "dftc", level, s, changes=changes_of(x))
                    out.append(Entry(_labels(study, SWEEP_BASE, "dftc", level, s, point=x), run,
                                     tuple(fault_free_runs(run))))
    return out


def diagnosed(main_rows: list[dict]) -> list[tuple[str, str, str]]:
    """(scenario, controller, observer) the diagnosis runs: on DIAGNOSIS_BASES, dftc at every observer
    level, and every other variant whose main runs diverge in at least DIAGNOSIS_SHARE of the seeds."""
    out = []
    for key, rows in _group(main_rows, ("scenario", "controller", "observer")).items():
        name, controller, _ = key
        if name in DIAGNOSIS_BASES and (controller == "dftc" or
                                        share([not r["completed"] for r in rows]) >= DIAGNOSIS_SHARE):
            out.append(key)
    return out


def diagnosis_entries(main_rows: list[dict], plan: Plan = Plan()) -> list[Entry]:
    """The first ``diagnosis_seeds`` seeds of each diagnosed variant with each DIAGNOSIS_CASES part of
    the preset removed ("as the preset" is the main study's run)."""
    out = []
    for name, controller, level in diagnosed(main_rows):
        base = realistic(name, plan)
        for case, changes in DIAGNOSIS_CASES.items():
            for s in range(1, min(plan.diagnosis_seeds, plan.seeds) + 1):
                run = study_variant(base, controller, level, s, changes=changes)
                out.append(Entry(_labels("diagnosis", name, controller, level, s, case=case), run))
    return out


# ----------------------------------------------------------------------------- per-run measures

def faulty_joint(trace) -> tuple[int | None, float | None]:
    """(joint, own onset) of the first fault (earliest onset, lowest joint); (None, None) without faults."""
    own = own_onsets(trace.fault_joints, trace.fault_onsets)
    if not own:
        return None, None
    j = min(own, key=lambda k: (own[k], k))
    return j, own[j]


def tracking_after(trace, joint: int, start: float) -> float | None:
    """RMS(q_d − q) of ``joint`` (1-based) over t >= ``start`` (metrics.rms: None without samples or
    when not finite)."""
    m = trace.t >= start
    with np.errstate(over="ignore", invalid="ignore"):
        e = trace.q_d[m, joint - 1] - trace.q[m, joint - 1]
    return rms(e)


def measure(trace, thresholds: np.ndarray | None, settings: dict) -> dict:
    """The per-run quantities of the module docstring. Without thresholds (no calibration, or one
    that diverged) the FDI fields are None and ``calibrated`` is false."""
    joint, onset = faulty_joint(trace)
    counted = trace.t >= float(settings["arm_after"])
    out = {"completed": bool(trace.completed), "t_end": float(trace.t[-1]) if trace.t.size else 0.0,
           "calibrated": thresholds is not None, "faulty_joint": joint,
           "monitored_s": float(np.count_nonzero(counted)) * trace.record_period,
           "nrmse": None, "tracking_faulty": None, "tracking_worst": None, "detection_delay": None,
           "isolated_joint": None, "false_alarms": None,
           "thresholds": None if thresholds is None else [float(x) for x in thresholds]}
    if joint is not None:
        out["nrmse"] = joint_metrics(trace)[joint - 1]["fault_estimate_nrmse"]
        out["tracking_faulty"] = tracking_after(trace, joint, onset)
        first = min(trace.fault_onsets)
        each = [tracking_after(trace, j, first) for j in range(1, trace.n_joints + 1)]
        out["tracking_worst"] = None if any(x is None for x in each) else max(each)
    if thresholds is not None:
        rep = fdi.detect(trace, thresholds, settings)
        out["false_alarms"] = rep["false_alarms"]
        out["isolated_joint"] = rep["isolated_joint"]
        if joint is not None:
            out["detection_delay"] = rep["joints"][joint - 1]["detection_delay"]
    return out


def detected_isolated(row: dict) -> bool:
    """The fault was detected and isolated on its joint, in a run that completed."""
    return bool(row["completed"] and row["calibrated"] and row["detection_delay"] is not None
                and row["isolated_joint"] == row["faulty_joint"])


# ----------------------------------------------------------------------------- running

def _chunks(keys: list[str], scenarios: dict[str, Scenario], budget_mb: float):
    """``keys`` in runs-per-call pieces whose record buffers stay within ``budget_mb``."""
    sc = scenarios[keys[0]]
    per_run = record_bytes(sc.n_joints, recording(sc.simulation)[3]) / 2 ** 20
    size = max(1, int(min(budget_mb, sc.simulation["max_record_mb"]) // max(per_run, 1e-9)))
    for k in range(0, len(keys), size):
        yield keys[k:k + size]


def _spread_order(key: str) -> str:
    """A fixed order unrelated to the variants: the runs of one variant (which may all stop early) do not
    crowd one thread's share of a batch (numba divides a batch into equal contiguous parts)."""
    return hashlib.sha256(key.encode()).hexdigest()


def simulate_unique(scenarios: dict[str, Scenario], reduce, threads=None, log=None, what="runs") -> dict:
    """reduce(scenario, trace) of every scenario (keyed by run_key), batched by arm and time grid."""
    groups: dict[str, list[str]] = defaultdict(list)
    for k in sorted(scenarios, key=_spread_order):
        groups[_batch_group(scenarios[k])].append(k)
    out, done, t0 = {}, 0, time.perf_counter()
    for keys in groups.values():
        for chunk in _chunks(keys, scenarios, RECORD_BUDGET_MB):
            traces = simulate_many([scenarios[k] for k in chunk], threads)
            for k, tr in zip(chunk, traces):
                out[k] = reduce(scenarios[k], tr)
            del traces
            done += len(chunk)
            if log:
                log(f"{what}: {done} of {len(scenarios)} simulated ({time.perf_counter() - t0:.0f} s)")
    return out


def run_entries(entries: list[Entry], threads=None, log=None, calibrations: dict | None = None) -> tuple[list, dict]:
    """Simulate what ``entries`` need, each distinct run once, and return (rows, counts): one row per
    entry, its labels and measure(). ``calibrations`` (run_key -> fdi.calibrate of that run) is reused
    and extended."""
    calibrations = {} if calibrations is None else calibrations
    need: dict[str, Scenario] = {}
    for e in entries:
        for c in e.calibration:
            k = run_key(c)
            if k not in calibrations:
                need.setdefault(k, c)
    calibrations.update(simulate_unique(need, lambda sc, tr: fdi.calibrate(tr, sc.fdi), threads, log,
                                        "calibration runs"))
    runs: dict[str, Scenario] = {}
    judged_as: dict[str, set] = defaultdict(set)     # a run judged against several calibration sets keeps each
    keys = []
    for e in entries:
        rk, cal = run_key(e.run), tuple(run_key(c) for c in e.calibration)
        runs.setdefault(rk, e.run)
        judged_as[rk].add(cal)
        keys.append((rk, cal))

    def reduce(sc, tr):
        return {cal: measure(tr, fdi.combine([calibrations[c] for c in cal])[0], sc.fdi)
                for cal in judged_as[run_key(sc)]}

    measured = simulate_unique(runs, reduce, threads, log, "judged runs")
    rows = [{**e.labels, **measured[rk][cal]} for e, (rk, cal) in zip(entries, keys)]
    return rows, {"calibration_runs_simulated": len(need), "judged_runs_simulated": len(runs)}


# ----------------------------------------------------------------------------- statistics

def quantiles(values) -> dict:
    """n, median and 90th percentile (numpy's linear interpolation) of the values that are not None
    and finite; median and p90 None without any."""
    x = np.array([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if x.size == 0:
        return {"n": 0, "median": None, "p90": None}
    return {"n": int(x.size), "median": float(np.median(x)), "p90": float(np.percentile(x, 90))}


def share(flags) -> float | None:
    """The share of true values; None without any."""
    flags = [bool(f) for f in flags]
    return sum(flags) / len(flags) if flags else None


def poisson_interval(count: int, exposure: float, level: float = 0.95) -> tuple[float, float]:
    """The exact (Garwood) interval of a Poisson rate: ``count`` events in ``exposure``:
    [chi2(a/2; 2k) / 2, chi2(1 - a/2; 2k + 2) / 2] / exposure, the lower end 0 for k = 0."""
    a = 1.0 - level
    lo = 0.0 if count == 0 else chi2.ppf(a / 2.0, 2 * count) / 2.0
    hi = chi2.ppf(1.0 - a / 2.0, 2 * count + 2) / 2.0
    return float(lo / exposure), float(hi / exposure)


def _group(rows: list[dict], keys: tuple) -> dict[tuple, list[dict]]:
    out: dict[tuple, list[dict]] = {}
    for r in rows:
        out.setdefault(tuple(r[k] for k in keys), []).append(r)
    return out


def summarize_runs(rows: list[dict]) -> dict:
    """The distribution of one set of runs (one variant's seeds): quantiles over the completed runs
    (detection delay: those that detected), shares over all runs."""
    done = [r for r in rows if r["completed"]]
    judged = [r for r in done if r["calibrated"]]
    return {
        "runs": len(rows),
        "diverged": share(not r["completed"] for r in rows),
        "divergence_time": quantiles(r["t_end"] for r in rows if not r["completed"]),
        "uncalibrated": sum(1 for r in rows if not r["calibrated"]),
        "nrmse": quantiles(r["nrmse"] for r in done),
        "detection_delay": quantiles(r["detection_delay"] for r in judged),
        "tracking_faulty": quantiles(r["tracking_faulty"] for r in done),
        "tracking_worst": quantiles(r["tracking_worst"] for r in done),
        "detected_isolated": share(detected_isolated(r) for r in rows) if any(r["calibrated"] for r in rows) else None,
        "any_false_alarm": share((r["false_alarms"] or 0) > 0 for r in judged) if judged else None,
    }


def summarize_false_alarms(rows: list[dict], level: float = 0.95) -> dict:
    """Alarm episodes per hour of monitored fault-free operation over the runs that completed and were
    calibrated, with its Poisson interval, and the share of those runs with any alarm."""
    ok = [r for r in rows if r["completed"] and r["calibrated"]]
    hours = sum(r["monitored_s"] for r in ok) / 3600.0
    episodes = sum(r["false_alarms"] for r in ok)
    lo, hi = poisson_interval(episodes, hours, level) if hours > 0 else (None, None)
    return {"runs": len(rows), "judged": len(ok), "diverged": sum(1 for r in rows if not r["completed"]),
            "uncalibrated": sum(1 for r in rows if r["completed"] and not r["calibrated"]),
            "hours": hours, "episodes": episodes, "rate_per_hour": episodes / hours if hours > 0 else None,
            "interval": [lo, hi], "level": level,
            "any_false_alarm": share(r["false_alarms"] > 0 for r in ok) if ok else None}


def summarize(rows: list[dict]) -> dict:
    """Every study's table, computed from the rows alone."""
    by = {s: [r for r in rows if r["study"] == s] for s in
          ("main", "practical_as_is", "false_alarm", "adaptation", "noise_sweep", "mismatch_sweep", "diagnosis")}
    out = {
        "main": [{"scenario": k[0], "controller": k[1], "observer": k[2], **summarize_runs(v)}
                 for k, v in _group(by["main"], ("scenario", "controller", "observer")).items()],
        "practical_as_is": [{"scenario": k[0], "observer": k[1], **summarize_runs(v)}
                            for k, v in _group(by["practical_as_is"], ("scenario", "observer")).items()],
        "false_alarm": [{"observer": k[0], **summarize_false_alarms(v)}
                        for k, v in _group(by["false_alarm"], ("observer",)).items()],
        "adaptation": [{"scenario": k[0], "adaptation": k[1], **summarize_runs(v)}
                       for k, v in _group(by["adaptation"], ("scenario", "adaptation")).items()],
        "diagnosis": [{"scenario": k[0], "controller": k[1], "observer": k[2], "case": k[3], **summarize_runs(v)}
                      for k, v in _group(by["diagnosis"], ("scenario", "controller", "observer", "case")).items()],
    }
    for s in ("noise_sweep", "mismatch_sweep"):
        out[s] = [{"point": k[0], "observer": k[1], **summarize_runs(v)}
                  for k, v in _group(by[s], ("point", "observer")).items()]
    return out


# ----------------------------------------------------------------------------- the study

MAX_SEEDS = 100_000


def check_seeds(seeds) -> None:
    """``seeds`` is a whole number in [1, MAX_SEEDS], or ScenarioError naming it."""
    if isinstance(seeds, bool) or not isinstance(seeds, int) or not 1 <= seeds <= MAX_SEEDS:
        raise ScenarioError(f"seeds: must be a whole number in [1, {MAX_SEEDS}], got {seeds!r}")


def _cpu_seconds() -> float:
    """User and system time of this process, all its threads."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def robustness(out_dir, docs_dir=None, threads=None, seeds=20, log=None, _plan: Plan | None = None) -> dict:
    """Run the studies; write DIR/robustness.json (every row, the summaries and how they were made),
    DIR/ROBUSTNESS.md and DIR/robustness_sweeps.png, and with ``docs_dir`` DOCS/ROBUSTNESS.md and
    DOCS/figures/robustness_sweeps.png. Returns the JSON document."""
    check_threads(threads)
    check_seeds(seeds)
    plan = _plan or Plan(seeds=seeds)
    t0, cpu0 = time.perf_counter(), _cpu_seconds()
    out = Path(out_dir)
    entries = plan_entries(plan)
    if log:
        log(f"robustness: {len(entries)} judged runs planned ({plan.seeds} seeds per variant)")
    calibrations: dict = {}
    rows, counts = run_entries(entries, threads, log, calibrations)
    if plan.diagnose:
        main = {(r["scenario"], r["controller"], r["observer"], r["seed"]): r for r in rows if r["study"] == "main"}
        more = diagnosis_entries(list(main.values()), plan)
        same = [e for e in more if not DIAGNOSIS_CASES[e.labels["case"]]]      # the main study's own runs
        new = [e for e in more if DIAGNOSIS_CASES[e.labels["case"]]]
        rows += [{**main[tuple(e.labels[k] for k in ("scenario", "controller", "observer", "seed"))], **e.labels}
                 for e in same]
        if new:
            if log:
                log(f"diagnosis: {len(new)} runs with one part of the preset removed")
            extra, c2 = run_entries(new, threads, log, calibrations)
            rows += extra
            counts = {k: counts[k] + c2[k] for k in counts}
    wall, cpu = time.perf_counter() - t0, _cpu_seconds() - cpu0
    probe = realistic(FALSE_ALARM_BASE, plan)
    meta = {
        "command": COMMAND, "cpu": cpu_name(), "platform": platform.platform(), "python": platform.python_version(),
        "threads": threads, "plan": {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(plan).items()},
        "calibration_runs": probe.fdi["calibration_runs"], "fdi": thaw(probe.fdi),
        "control_period": probe.simulation["control_period"], "dt": probe.simulation["dt"],
        "study_gains": STUDY_GAINS, "adaptation_off": ADAPTATION_OFF, "spread_cap": SPREAD_CAP,
        "mismatch": {str(x): mismatch_changes(x) for x in plan.mismatch},
        "diagnosis_cases": DIAGNOSIS_CASES, "rows": len(rows), **counts,
        "runs_simulated": counts["calibration_runs_simulated"] + counts["judged_runs_simulated"],
        "wall_time_s": wall, "cpu_time_s": cpu,
    }
    doc = {"meta": meta, "summary": summarize(rows), "rows": rows}
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / "robustness.json", json.dumps(doc, indent=1, default=_json) + "\n")
    write_documents(doc, out, docs_dir)
    if log:
        log(f"robustness: {meta['runs_simulated']} runs simulated in {wall:.0f} s")
    return doc


def write_documents(doc: dict, out_dir, docs_dir=None) -> None:
    """From the JSON document alone: DIR/ROBUSTNESS.md and DIR/robustness_sweeps.png, and with
    ``docs_dir`` DOCS/ROBUSTNESS.md and DOCS/figures/robustness_sweeps.png."""
    from dftc.studies.robustness_doc import document
    from dftc.figures.robustness_plot import plot_sweeps
    out = Path(out_dir)
    plot_sweeps(doc["summary"], out / "robustness_sweeps.png")
    write_text(out / "ROBUSTNESS.md", document(doc, image_prefix=""))
    if docs_dir is not None:
        docs = Path(docs_dir)
        (docs / "figures").mkdir(parents=True, exist_ok=True)
        plot_sweeps(doc["summary"], docs / "figures" / "robustness_sweeps.png")
        write_text(docs / "ROBUSTNESS.md", document(doc, image_prefix="figures/"))


def _json(x):
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, np.bool_):
        return bool(x)
    raise TypeError(f"not JSON: {type(x).__name__}")


__all__ = ["robustness", "Plan", "plan_entries", "run_entries", "measure", "summarize", "quantiles", "share",
           "poisson_interval", "STUDY_GAINS", "ADAPTATION_OFF"]
