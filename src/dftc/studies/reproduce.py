"""The paper's two simulations, end to end: runs, fault-free twins, a step check, report.

trace.npz keeps every RECORD_EVERY-th control sample (1 ms at the paper's 0.1 ms period) and the
loop's tallies, from which its metrics and detection are those of every sample (engine/tally.py);
the figures are drawn from every sample of the run; the twins and the step check's runs record
every RECORD_EVERY-th sample alone. ``record_every = 1`` keeps every sample everywhere.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

from dftc.io import atomic
from dftc.analysis import fdi
from dftc.io.atomic import write_text
from dftc.analysis.metrics import run_metrics
from dftc.studies.outputs import json_safe, write_run
from dftc.studies.report import STEP_TOLERANCE, write_report
from dftc.studies.regimes import check_name_room
from dftc.io.scenario import PAPER, Scenario, ScenarioError, shipped
from dftc.engine.build import build
from dftc.engine.sim import simulate
from dftc.engine.watch import Watch, twin_watch


def fault_free_runs(sc: Scenario) -> list[Scenario]:
    """The ``fdi.calibration_runs`` fault-free runs that set the detection thresholds of ``sc``
    (names suffixed _nofault, _nofault2, ...), each with its own noise, none the noise of ``sc``
    (fdi.calibration_runs)."""
    runs = fdi.calibration_runs(sc.run, sc.fdi["calibration_runs"])
    names = [sc.name + "_nofault" + (str(k) if k > 1 else "") for k in range(1, len(runs) + 1)]
    check_name_room(sc.name, names[-1])
    return [sc.replace({"faults": [], "name": name, "run": run}) for name, run in zip(names, runs)]


def fault_free(sc: Scenario) -> Scenario:
    """The same scenario without its faults (name suffixed _nofault): its first calibration run."""
    return fault_free_runs(sc)[0]


def _changes(base: dict, other: dict) -> list[dict]:
    rows = []
    for jb, jh in zip(base["joints"], other["joints"]):
        for key, vb in jb.items():
            vh = jh[key]
            if key in ("joint", "faulty", "fault_onset") or vb is None or vh is None:
                continue
            scale = max(abs(vb), abs(vh))
            rel = abs(vh - vb) / scale if scale > 0 else 0.0
            rows.append({"joint": jb["joint"], "metric": key, "base": vb, "other": vh, "relative_change": rel})
    return rows


RECORD_EVERY = 10


def recorded(sc: Scenario, every: int) -> Scenario:
    """``sc`` recording every ``every``-th control sample (its metrics do not change)."""
    return sc.with_simulation(record_every=int(every))


def step_check(sc: Scenario, perturbation: float = 1e-9) -> dict:
    """Rerun with the plant step halved and quartered (controller period unchanged).

    Reports the relative change of every metric. For scale, the scenario is also rerun at its
    own step with every initial joint angle moved by +-``perturbation`` rad: under the printed
    hard-switching gains the closed loop is sensitive to its initial state, and the spread of
    those reruns shows how repeatable each metric can be at all.
    """
    dt = sc.simulation["dt"]
    base = json_safe(run_metrics(simulate(sc)))
    steps = {}
    for div in (2, 4):       # each control sample is div plant steps: the same recorded samples
        other = json_safe(run_metrics(simulate(sc.with_simulation(dt=dt / div))))
        rows = _changes(base, other)
        steps[div] = {"dt": dt / div, "rows": rows, "worst": max(rows, key=lambda r: r["relative_change"])}
    q0 = build(sc).q0
    spread: dict[tuple, float] = {}
    for sign in (1.0, -1.0):
        nudged = json_safe(run_metrics(simulate(sc.with_simulation(q0=[float(v + sign * perturbation) for v in q0]))))
        for r in _changes(base, nudged):
            key = (r["joint"], r["metric"])
            spread[key] = max(spread.get(key, 0.0), r["relative_change"])
    w = steps[2]["worst"]
    return {"scenario": sc.name, "dt": dt, "control_period": sc.simulation["control_period"],
            "halved": steps[2], "quartered": steps[4], "worst": w,
            "passed": w["relative_change"] < STEP_TOLERANCE, "perturbation_rad": perturbation,
            "spread_of_worst": spread[(w["joint"], w["metric"])],
            "quartered_same_metric": next(r for r in steps[4]["rows"]
                                          if (r["joint"], r["metric"]) == (w["joint"], w["metric"])),
            "largest_spread": max(({"joint": k[0], "metric": k[1], "relative_change": v} for k, v in spread.items()),
                                  key=lambda r: r["relative_change"])}


@dataclass
class Reproduction:
    metrics: dict        # scenario name -> metrics
    fault_free: dict     # scenario name -> metrics of its fault-free twin over the faulty run's windows
    scenarios: dict      # scenario name -> Scenario
    step: dict           # scenario name -> step_check result


class Progress:
    """Lines ``[k/N] what (s) · elapsed · about T left``, the time left from the work done so far
    (a step's work: its plant steps times its joints)."""

    def __init__(self, work: list[float], log):
        self.work, self.k, self.done, self.log = work, 0, 0.0, log
        self.t0 = self.last = time.perf_counter()

    def step(self, what: str) -> None:
        now = time.perf_counter()
        self.done += self.work[self.k]
        self.k += 1
        left = (now - self.t0) * (sum(self.work) - self.done) / self.done
        tail = f", about {left:.0f} s left" if self.k < len(self.work) else ""
        self.log(f"[{self.k}/{len(self.work)}] {what} ({now - self.last:.1f} s; {now - self.t0:.0f} s so far{tail})")
        self.last = now


STEP_CHECK_WORK = 1 + 2 + 4 + 2      # the run at dt, dt / 2 and dt / 4, and the two nudged ones
FIGURES_WORK = 8                     # the figures of a run take about as long as 8 runs


def work_of(scenarios, figures: bool, check_step: bool) -> list[float]:
    """Each step's work (Progress): per scenario its twin, its run (with figures), its step check."""
    work = []
    for sc in scenarios:
        unit = sc.simulation["duration"] / sc.simulation["dt"] * sc.n_joints
        work += [unit, (1 + FIGURES_WORK * figures) * unit] + ([STEP_CHECK_WORK * unit] if check_step else [])
    return work


def reproduce(out_dir: str | Path, figures: bool = True, check_step: bool = True,
              docs_dir: str | Path | None = None, log=print, record_every: int = RECORD_EVERY) -> Reproduction:
    """Run both paper configurations; write DIR/<name>/..., DIR/report.md (and docs if asked).
    Each run records every ``record_every``-th control sample (module docstring)."""
    scenarios = {name: shipped(name) for name in PAPER}
    try:
        recorded(scenarios[PAPER[0]], record_every)
    except ScenarioError as exc:        # the schema's bound, under this function's name and the option's
        raise ScenarioError(str(exc).replace("simulation.record_every", "record_every (--record-every)")) from None
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res = Reproduction({}, {}, {}, {})
    progress = Progress(work_of(scenarios.values(), figures, check_step), log)
    for name, sc in scenarios.items():
        res.scenarios[name] = sc
        twin = simulate(recorded(fault_free(sc), record_every), twin_watch(sc.faults))   # it sets the thresholds
        progress.step(f"{name} without its fault")
        tr = simulate(sc, Watch(thresholds=fdi.calibrated(twin, sc.fdi), tally_all=record_every > 1))
        if not tr.completed:
            log(f"{name}: {tr.message}")
        res.metrics[name] = write_run(tr, out, figures, fault_free=twin, fdi_settings=sc.fdi, record_every=record_every)
        write_run(twin, out, figures=False)
        res.fault_free[name] = json_safe(run_metrics(twin, windows_of=tr))
        progress.step(f"{name}, its metrics and figures")
        del tr, twin
        if check_step:
            res.step[name] = step_check(recorded(sc, record_every))
            write_text(out / name / "step_check.json", json.dumps(res.step[name], indent=2) + "\n")
            progress.step(f"step check for {name} (dt halved and quartered)")
    write_report(res, out / "report.md", image_prefix="")
    if docs_dir is not None:
        docs = Path(docs_dir)
        fig_dir = docs / "figures"
        for name in PAPER:
            (fig_dir / name).mkdir(parents=True, exist_ok=True)
            for png in (out / name).glob("*.png"):
                atomic.copy(png, fig_dir / name / png.name)
        write_report(res, docs / "REPRODUCTION.md", image_prefix="figures/")
    return res
