"""``dftc tuning --rank``: do the 3 s runs that make tuning's tunes evaluate rank trials as runs of the
verdicts' length (ROBUSTNESS.md's 20 s) do? (docs/TUNING_RANK.md)

For each of RANK_VARIANTS it runs that variant's tune exactly as make tuning does (the same tuning
file, seed and budget, so the same trials), then every trial's gains, and the file's own, on the
held-out set (seeds 21 to 25, which the tune never saw) with the runs 3 s long, as the tune's, and
LONG_SETS of them, spread evenly over that ranking (``spread``), with the runs 20 s long, the fault
still at 1.5 s (recovery judged over [2.5 s, end]). Each set of gains gets the tune's objective;
the agreement is Spearman's rank correlation over the sets feasible on both, and where the 3 s
runs' best set ranks on the 20 s runs.
"""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from scipy.stats import spearmanr

from dftc.io.atomic import write_text
from dftc.io.toml_out import dumps
from dftc.studies.tune.store import trial_label
from dftc.studies.tune.trials import result_of, trial_campaign
from dftc.studies.tuning_doc import listed
from dftc.studies.tuning_study import ARMS, HELD_OUT_FAULTS, TRIALS, tuning_file, variant_name, write_base

RANK_VARIANTS = (("paper_config_a", "dftc", "torque_sensor"),)
DURATIONS = (3.0, 20.0)
LONG_SETS = 12       # the sets of gains the 20 s runs check, spread over the 3 s runs' ranking
FILE = "file"        # the label of the file's own gains (the study gains)
COMMAND = "make tuning-rank"


def with_duration(c, duration: float):
    """The campaign ``c`` with every run ``duration`` s long (its own name, so its own runs)."""
    name = f"{c.name}_{duration:g}s"[:100]
    sets = {**c.set, "simulation.duration": float(duration)}
    raw = {**c.raw, "name": name, "set": {**c.raw.get("set", {}), "simulation.duration": float(duration)}}
    return dataclasses.replace(c, name=name, set=sets, raw=raw)


def agreement(a: dict, b: dict) -> dict:
    """Spearman's rho of two {label: objective} over the labels both hold (feasible on both), and the
    rank (1 = best) on ``b`` of ``a``'s best."""
    common = sorted(set(a) & set(b), key=str)
    if len(common) < 3:
        return {"n": len(common), "spearman": None, "best_rank": None}
    rho = float(spearmanr([a[k] for k in common], [b[k] for k in common]).statistic)
    best = min(common, key=lambda k: (a[k], str(k)))
    order = sorted(common, key=lambda k: (b[k], str(k)))
    return {"n": len(common), "spearman": rho, "best": best, "best_rank": order.index(best) + 1,
            "best_of_b": order[0]}


def spread(objectives: dict, k: int) -> list:
    """``k`` labels spread evenly over the ranking of ``objectives`` (infeasible ones, None, last), the
    best and the worst included: the sets the long runs check."""
    order = sorted(objectives, key=lambda x: (objectives[x] is None, objectives[x] or 0.0, str(x)))
    if len(order) <= k:
        return order
    return [order[round(i * (len(order) - 1) / (k - 1))] for i in range(k)]


def rank_variant(tune, folder: Path, client) -> dict:
    from dftc.studies.tune import run_tune
    from dftc.studies.tune.execute import Evaluator
    res = run_tune(tune, folder, scheduler=client, progress=False)
    sets = {FILE: {}, **{t["number"]: t["params"] for t in res["trials"]}}
    out = {}
    for d in DURATIONS:
        held = with_duration(tune.held_out, d)
        got: dict = {}

        def done(label, c, store, params_of=sets, got=got):
            got[label] = result_of(tune, c, store, label, params_of[label])

        if d == DURATIONS[0]:
            labels = list(sets)
        else:       # the long runs check LONG_SETS of them, spread over the short runs' ranking
            first = out[DURATIONS[0]]
            labels = spread({k: r["objective"] if r["feasible"] else None for k, r in first.items()}, LONG_SETS)
        jobs = [(label, trial_campaign(held, label, sets[label]), folder / "rank" / f"{d:g}s" / trial_label(label))
                for label in labels]
        Evaluator(client).run(jobs, done)
        out[d] = got
    feasible = {d: {str(k): r["objective"] for k, r in out[d].items() if r["feasible"]} for d in DURATIONS}
    return {"variant": tune.name, "sets": {f"{d:g}": len(out[d]) for d in DURATIONS},
            "objective": {f"{d:g}": {str(k): r["objective"] for k, r in out[d].items()} for d in DURATIONS},
            "feasible": {f"{d:g}": sorted(feasible[d]) for d in DURATIONS},
            "agreement": agreement(feasible[DURATIONS[0]], feasible[DURATIONS[1]])}


def rank_study(out, docs=None, workers=None, log=print) -> dict:
    """Every RANK_VARIANTS' tune and its held-out runs at both lengths in DIR/<variant>/ (resumable);
    DIR/rank.json, and with ``docs`` docs/TUNING_RANK.md."""
    from dftc.studies.campaign.execute import connect
    from dftc.studies.tune import from_dict
    out = Path(out)
    for a in ARMS:
        write_base(a, out / "bases")
    client, cluster = connect(None, workers)
    rows = []
    try:
        for arm, controller, observer in RANK_VARIANTS:
            raw = tuning_file(arm, controller, observer, f"../bases/{arm}_study.toml", TRIALS)
            folder = out / variant_name(arm, controller, observer)
            folder.mkdir(parents=True, exist_ok=True)
            write_text(folder / "tune.toml", dumps(raw))
            row = rank_variant(from_dict(raw, str(folder / "tune.toml")), folder, client)
            rows.append(row)
            if log:
                g = row["agreement"]
                log(f"{row['variant']}: rho {g['spearman']} over {g['n']} sets; the 3 s best ranks "
                    f"{g['best_rank']} on 20 s runs")
    finally:
        import logging
        logging.getLogger("distributed").setLevel(logging.CRITICAL)
        client.close()
        cluster.close()
    doc = {"durations": list(DURATIONS), "trials": TRIALS, "long_sets": LONG_SETS, "variants": rows}
    write_text(out / "rank.json", json.dumps(doc, indent=1) + "\n")
    if docs is not None:
        write_text(Path(docs) / "TUNING_RANK.md", document(doc))
    return doc


def _g(x) -> str:
    return "—" if x is None else f"{x:.3g}"


def document(doc: dict) -> str:
    a, b = (f"{d:g}" for d in doc["durations"])
    lines = ["# Do short runs rank trials as the verdicts' runs do?", "",
             f"Generated by `{COMMAND}` (`dftc tuning --rank --out out/tuning_rank --docs docs`; "
             "src/dftc/studies/tuning_rank.py). make tuning evaluates every trial on 3 s runs, while the "
             "verdicts of docs/ROBUSTNESS.md use 20 s runs. Here each variant's tune is run as make tuning "
             f"runs it ({doc['trials']} TPE trials, the same trials), every trial's gains and the file's own are "
             "run on the held-out set (seeds 21 to 25, with and without the payload, fault-free runs, bias faults "
             f"of {listed(HELD_OUT_FAULTS['bias'])} N m and an incipient one of {listed(HELD_OUT_FAULTS['incipient'])} "
             f"N m on every joint, at 1.5 s) with runs {a} s long, and "
             f"{doc.get('long_sets', LONG_SETS)} of them, spread evenly over that ranking from its best to its "
             f"worst, with runs {b} s long; each is judged by the tune's objective (docs/TUNING_FILES.md). Agreement: "
             "Spearman's rank correlation over the sets of gains feasible on both, and the rank on the "
             f"{b} s runs of the set that is best on the {a} s runs.", "",
             f"| variant | sets of gains ({a} s / {b} s) | feasible on {a} s | feasible on {b} s | Spearman ρ | "
             f"the {a} s best ranks on {b} s | its objective, {a} s → {b} s | best on {b} s |",
             "|---|---|---|---|---|---|---|---|"]
    for r in doc["variants"]:
        g = r["agreement"]
        best = g.get("best")
        ob = (f"{_g(r['objective'][a].get(best))} → {_g(r['objective'][b].get(best))}" if best is not None else "—")
        top = g.get("best_of_b")
        lines.append(f"| {r['variant']} | {r['sets'][a]} / {r['sets'][b]} | {len(r['feasible'][a])} | {len(r['feasible'][b])} | "
                     f"{_g(g['spearman'])} | {g['best_rank'] if g['best_rank'] else '—'} of {g['n']} | {ob} | "
                     f"{'—' if top is None else (top if top == FILE else 'trial ' + top)} "
                     f"({_g(r['objective'][b].get(top)) if top is not None else '—'}) |")
    return "\n".join(lines) + "\n"
