"""``dftc evaluate``: compare on the paper's two faults and on faults from the library; EVALUATION.md.

Each scenario of SCENARIOS goes through compare.compare into DIR/<scenario>/. The document is
generated from the rows alone (``document``): every number in it is a row's value or computed
from rows, and the goals and the closing advice are evaluated on them, so both stay true when
the numbers change. Every faulty joint of a scenario is judged, each over its own windows
(analysis/metrics.py); a scenario with several faulty joints counts as one case per faulty joint.

Where each part lives: the scenarios, the goals and the row selection in evaluation_cases.py, the
document in evaluation_doc.py, its advice in evaluation_advice.py; this module re-exports their names.
"""
from __future__ import annotations

from pathlib import Path

from dftc.io import atomic
from dftc.studies.compare import compare
from dftc.studies.evaluation_advice import advice  # noqa: F401  (re-exported)
from dftc.studies.evaluation_cases import (  # noqa: F401  (re-exported)
    COMMAND, DETECTION_GOAL, FALSE_ESTIMATE_GOAL, GOAL_TITLES, LIBRARY, NRMSE_GOAL, ROTOR, SCENARIOS, SETTLING_GOAL,
    SWEEP_RATIO, TRANSIENT_FACTOR, faulty_joints, first_faulty_joint, first_onset_joints, goals, pick)
from dftc.studies.evaluation_doc import READING, SCENARIO_COLUMNS, UNITS, document  # noqa: F401  (re-exported)
from dftc.io.scenario import PAPER, Scenario, shipped


def evaluate(out_dir: str | Path, docs_dir: str | Path | None = None, threads: int | None = None,
             names=SCENARIOS, log=print) -> dict[str, list[dict]]:
    """compare() every scenario of ``names`` into DIR/<name>/; write DIR/EVALUATION.md (and, with
    ``docs_dir``, DOCS/EVALUATION.md and DOCS/figures/evaluation/<name>.png). Returns name -> rows."""
    out = Path(out_dir)
    results: dict[str, list[dict]] = {}
    info: dict[str, dict] = {}
    for name in names:
        sc = shipped(name)
        if log:
            log(f"comparing {name} ({sc.n_joints} joints) ...")
        results[name] = compare(sc, out / name, threads, log=log)
        info[name] = scenario_info(sc)
    from dftc.studies.compare import write_rows
    from dftc.studies.regime_sweep import sweep
    swept = sweep(threads, [n for n in PAPER if n in names], log=log)
    out.mkdir(parents=True, exist_ok=True)
    if swept:
        write_rows(swept, out / "regime_sweep.csv")
    atomic.write_text(out / "EVALUATION.md", document(results, info, lambda n: f"{n}/comparison.png", swept))
    if docs_dir is not None:
        docs = Path(docs_dir)
        figs = docs / "figures" / "evaluation"
        figs.mkdir(parents=True, exist_ok=True)
        for name in results:
            atomic.copy(out / name / "comparison.png", figs / f"{name}.png")
        atomic.write_text(docs / "EVALUATION.md", document(results, info, lambda n: f"figures/evaluation/{n}.png",
                                                            swept))
    return results


def scenario_info(sc: Scenario) -> dict:
    """What the document says about a scenario besides its rows."""
    return {"description": sc.description, "faults": sc.faults, "n_joints": sc.n_joints,
            "baselines": sc.baselines, "controller": sc.controller}
