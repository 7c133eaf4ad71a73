"""The paper's two simulations, end to end: runs, fault-free twins, a step check, report."""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from dftc.io import atomic
from dftc.analysis import fdi
from dftc.io.atomic import write_text
from dftc.analysis.metrics import run_metrics
from dftc.studies.outputs import json_safe, write_run
from dftc.studies.report import STEP_TOLERANCE, write_report
from dftc.studies.regimes import check_name_room
from dftc.io.scenario import PAPER, Scenario, shipped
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
    for div in (2, 4):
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


def reproduce(out_dir: str | Path, figures: bool = True, check_step: bool = True,
              docs_dir: str | Path | None = None, log=print) -> Reproduction:
    """Run both paper configurations; write DIR/<name>/..., DIR/report.md (and docs if asked)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res = Reproduction({}, {}, {}, {})
    for name in PAPER:
        sc = shipped(name)
        res.scenarios[name] = sc
        log(f"running {name} without its fault ...")     # first: it sets the run's thresholds
        twin = simulate(fault_free(sc), twin_watch(sc.faults))
        log(f"running {name} ...")
        tr = simulate(sc, Watch(thresholds=fdi.calibrated(twin, sc.fdi)))
        if not tr.completed:
            log(f"{name}: {tr.message}")
        res.metrics[name] = write_run(tr, out, figures, fault_free=twin, fdi_settings=sc.fdi)
        write_run(twin, out, figures=False)
        res.fault_free[name] = json_safe(run_metrics(twin, windows_of=tr))
        if check_step:
            log(f"step check for {name} (dt halved) ...")
            res.step[name] = step_check(sc)
            write_text(out / name / "step_check.json", json.dumps(res.step[name], indent=2) + "\n")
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
