"""The judged runs of the robustness study (``Entry`` per run): every study's scenarios and seeds."""
from __future__ import annotations

import math

from dftc.io import realism
from dftc.studies.regimes import variant
from dftc.studies.reproduce import fault_free_runs
from dftc.studies.robustness_cases import (ADAPTATION_OFF, CONTROL_PERIOD, DIAGNOSIS_BASES, DIAGNOSIS_CASES,
                                           DIAGNOSIS_SHARE, FALSE_ALARM_BASE, FALSE_ALARM_HOURS, LEVELS,
                                           GAINS, MISMATCH_KEYS, ONSET_SHARE, RELATIVE_SPREADS, SPREAD_CAP,
                                           STUDY_GAINS, SWEEP_BASE, TUNED_BASES, TUNED_FALSE_ALARM, TUNED_LEVELS,
                                           TUNED_SEED_FROM, Entry, Plan)
from dftc.studies.robustness_stats import _group, share
from dftc.studies.tuned_gains import tuned_changes
from dftc.io.scenario import PAPER, Scenario, shipped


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
    controllers (``gains = "practical"``: the regime as it is) and then any further ``changes``."""
    v = variant(base, controller, "practical", observer, faults)
    more = {"seed": seed}
    if controller.startswith("dftc") and gains == "study":
        more.update(STUDY_GAINS)
    return v.replace({**more, **(changes or {})})


def mismatch_changes(factor: float) -> dict:
    """The preset's spreads and payload times ``factor`` (relative spreads capped at SPREAD_CAP)."""
    base = realism.REALISTIC["uncertainty"]
    out = {}
    for k in MISMATCH_KEYS:
        x = base[k] * factor
        out[f"uncertainty.{k}"] = min(x, SPREAD_CAP) if k in RELATIVE_SPREADS else x
    return out


def false_alarm_runs(sc: Scenario, hours: float = FALSE_ALARM_HOURS) -> int:
    """Fault-free runs of ``sc``'s length that together monitor at least ``hours`` (from fdi.arm_after on)."""
    per_run = sc.simulation["duration"] - sc.fdi["arm_after"]
    return math.ceil(hours * 3600.0 / per_run - 1e-9)


def false_alarm_plan(sc: Scenario, plan: Plan, total: int | None = None, seeds: range | None = None
                     ) -> list[tuple[int, list[int]]]:
    """(seed, run numbers) of the judged fault-free runs: ``seeds`` (default the main study's 1..``seeds``),
    each with enough noise realisations for ``total`` runs (default ``plan.false_alarm_runs``, else
    FALSE_ALARM_HOURS) in all. The run numbers are 0 and those after the calibration runs
    (1..calibration_runs), so that every judged run is judged by the seed's calibration runs, the very
    thresholds of its faulty runs, and none of them is one of those."""
    seeds = seeds or range(1, plan.seeds + 1)
    total = total or plan.false_alarm_runs or false_alarm_runs(sc)
    k = sc.fdi["calibration_runs"]
    per_seed = math.ceil(total / len(seeds))
    return [(s, [0, *range(k + 1, k + per_seed)]) for s in seeds]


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


def tuned_entries(plan: Plan = Plan()) -> list[Entry]:
    """Study "tuned": on TUNED_BASES, every controller at every TUNED_LEVELS level with the study gains and
    with the shipped tuned gains (label ``gains``), seeds TUNED_SEED_FROM.. (``plan.tuned_seeds`` of them),
    each judged by its own calibration runs; and study "false_alarm_tuned": dftc with the tuned gains,
    fault-free, on TUNED_FALSE_ALARM's arms and levels, enough runs on those seeds for FALSE_ALARM_HOURS
    each."""
    if not plan.tuned_seeds:
        return []
    seeds = range(TUNED_SEED_FROM, TUNED_SEED_FROM + plan.tuned_seeds)
    out: list[Entry] = []
    for name in (n for n in TUNED_BASES if n in plan.bases):
        base = realistic(name, plan)
        for controller in plan.controllers:
            for level in TUNED_LEVELS:
                tuned = tuned_changes(name, controller, level, plan.tuned)
                for gains in GAINS:
                    for s in seeds:
                        run = study_variant(base, controller, level, s, changes=tuned if gains == "tuned" else None)
                        out.append(Entry(_labels("tuned", name, controller, level, s, gains=gains), run,
                                         tuple(fault_free_runs(run))))
        if "dftc" not in plan.controllers:
            continue
        for level in TUNED_FALSE_ALARM.get(name, ()):
            tuned = tuned_changes(name, "dftc", level, plan.tuned)
            for s, runs in false_alarm_plan(base, plan, plan.tuned_false_alarm_runs, seeds):
                first = study_variant(base, "dftc", level, s, faults=False, changes=tuned)
                cal = tuple(fault_free_runs(first))
                for r in runs:
                    out.append(Entry(_labels("false_alarm_tuned", name, "dftc", level, s, run=r, gains="tuned"),
                                     first.replace("run", r), cal))
    return out
