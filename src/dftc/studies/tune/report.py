"""What a finished tune writes: the held-out runs, DIR/results.json, best.toml, report.md, figures/.

The held-out campaign runs the chosen gains (the best feasible trial, or up to held_out_trials of
the Pareto front) and the file's own gains, which also run on the evaluation set, so that the
report sets the tuned gains against the file's on seeds and faults tuning never saw.
"""
from __future__ import annotations

import json
from pathlib import Path

from dftc.io.atomic import write_text
from dftc.io.toml_out import dumps
from dftc.studies.campaign.expand import runs, scenario_of
from dftc.studies.tune import objective, plots, study as st
from dftc.studies.tune.objective import NO_LIMIT, TERMS

BASE = "base"      # the file's own gains


def _faulty_limit(tune) -> str:
    """", and at most N in the faulty runs (...)" where the file limits them (no limit: empty)."""
    n = tune.constraints.get("faulty_false_alarms", NO_LIMIT)
    return "" if n >= NO_LIMIT else f", and {n} in the faulty runs (healthy joints, or before the onset)"

def chosen(tune, results: list[dict], file_gains: dict | None = None) -> list[dict]:
    """The gains the held-out set runs: the Pareto front's first held_out_trials, or the best feasible
    trial; the file's own gains (``file_gains``, their result on the evaluation set) where feasible are a
    candidate too: on the front where no trial dominates them, and the best where better than every
    trial (a tune never hands back worse gains than it was given)."""
    own = [file_gains] if file_gains is not None and file_gains["feasible"] else []
    if tune.multi:
        f = objective.front(results + own, tune.objectives)
        return sorted(f, key=lambda r: ([r["terms"][k] for k in tune.objectives], r["number"] == BASE,
                                        -1 if r["number"] == BASE else r["number"]))[:tune.held_out_trials]
    b = objective.best(results)
    if own and (b is None or file_gains["objective"] < b["objective"]):
        return own
    return [b] if b else []


def best_scenarios(tune, params: dict, number) -> dict:
    """base -> the scenario text of the evaluation set's first faulty run on that base (its first run
    where it has no faulty one) with ``params``: what ``dftc run`` runs."""
    from dftc.studies.tune.trials import trial_campaign
    c = trial_campaign(tune.campaign, "best", params)
    rows = runs(c)
    out = {}
    for base in c.bases:
        mine = [r for r in rows if r["base"] == base]
        axes = next((r for r in mine if r["fault_kind"] != "none"), mine[0])
        sc = scenario_of(c, axes, 0)
        given = dict(sc.given)
        given["name"] = f"{tune.name}_best_{Path(base).stem}"[:200]
        whose = "its own gains (no trial of" if number == BASE else f"trial {number}'s gains (of"
        given["description"] = (f"{base} with {whose} tune {tune.name}), on the evaluation set's first faulty run")
        robot = dict(given.get("robot", {}))
        urdf = robot.get("urdf")
        if isinstance(urdf, str) and (urdf.endswith(".urdf") or "/" in urdf) and not Path(urdf).is_absolute():
            robot["urdf"] = str((Path(c.scenarios[base].source).resolve().parent / urdf).resolve())
            given["robot"] = robot
        header = (f"# {tune.name}: the best trial's gains on {base} (dftc tune; its report.md says how they were "
                  "found and how they hold on the held-out set)\n")
        out[base] = header + dumps(given)
    return out


def _row(label: str, res: dict | None) -> str:
    if res is None:
        return f"| {label} | – | – | – | – | " + " | ".join("–" for _ in TERMS) + " |"
    t = res["terms"]
    share = res.get("in_time")
    timely = "–" if share is None else f"{100 * share:.0f} %"
    return (f"| {label} | {res['objective']:.4g} | {res['diverged']} | {res['false_alarms']} | {timely} | "
            + " | ".join(f"{t[k]:.3g}" for k in TERMS) + " |")


def by_kind(tune, store, picks) -> list[str]:
    """On the held-out set: each chosen trial's share of faults isolated within delay_scale, by fault kind,
    and the most a perfect estimate could isolate within it against the same thresholds (reach.py)."""
    from dftc.studies.campaign.store import Store
    from dftc.studies.tune.objective import in_time
    from dftc.studies.tune.reach import reachable
    lines = []
    for r in picks:
        runs = Store(store.trial_dir(r["number"], True)).read("runs").to_pylist()
        joints = Store(store.trial_dir(r["number"], True)).read("joints").to_pylist()
        kinds = [k for k in dict.fromkeys(x["fault_kind"] for x in runs) if k != "none"]
        cells = []
        for k in kinds:
            mine = [x for x in runs if x["fault_kind"] == k]
            share = in_time(mine, tune.delay_scale)
            bound = reachable(mine, joints, tune.held_out.fault_parameters, tune.delay_scale)
            cells.append(f"{k} {'–' if share is None else f'{100 * share:.0f} %'} of {len(mine)}"
                         + ("" if bound is None else f" (a perfect estimate: at most {100 * bound:.0f} %)"))
        alarms = sum(int(x["false_alarms"] or 0) for x in runs if x["fault_kind"] != "none")
        lines.append(f"- trial {r['number']}: " + ", ".join(cells)
                     + f"; false alarms in the faulty runs (healthy joints, or before the onset): {alarms}")
    if not lines:
        return []
    return ["", f"Held-out faults isolated within {tune.delay_scale * 1e3:g} ms of their onset, by kind (in "
                f"brackets: the share whose torque exceeds its joint's threshold within {tune.delay_scale * 1e3:g} "
                "ms, the most an estimate no larger than the fault could isolate):", ""] + lines


def markdown(tune, results, picks, train_base, held, importances, wall, kinds=()) -> str:
    n_runs = results[0]["runs"] if results else 0
    lines = [f"# Tune {tune.name}", "",
             f"Sampler {tune.sampler} (seed {tune.seed}), {len(results)} trials in generations of {tune.generation}, "
             f"{n_runs} runs each (their fault-free calibration runs besides); held-out set: "
             f"{held[BASE]['runs'] if held.get(BASE) else 0} runs per set of gains. Regenerate with "
             f"`dftc tune {Path(tune.source).name} --out DIR`.", "",
             "## Parameters", "", "| field | range | scale | file's value | best |", "|---|---|---|---|---|"]
    best = picks[0] if picks else None
    for p in tune.params:
        value = best["params"].get(p.path, p.start) if best else None
        b = "–" if value is None else f"{value:.6g}"
        start = "–" if p.start is None else f"{p.start:.6g}"
        lines.append(f"| `{p.path}` | [{p.low:.6g}, {p.high:.6g}] | {'log' if p.log else 'linear'} | {start} | {b} |")
    weights = ", ".join(f"{k} {w:g}" for k, w in tune.weights.items() if w)
    what = (f"objectives {', '.join(tune.objectives)} (Pareto front)" if tune.multi else f"weighted sum: {weights}")
    lines += ["", "## Objective", "",
              f"{what}; constraints: at most {tune.constraints['diverged']} runs that do not complete and "
              f"{tune.constraints['false_alarms']} false alarms in the fault-free runs{_faulty_limit(tune)} (an "
              "infeasible trial is never best). Every term is 0 at best and capped at 10 (docs/TUNING_FILES.md).", "",
              f"Feasible trials: {sum(r['feasible'] for r in results)} of {len(results)}.", "",
              "## Chosen gains against the file's, evaluation and held-out sets", "",
              f"| gains, set | objective | diverged | false alarms | isolated within {tune.delay_scale * 1e3:g} ms | "
              + " | ".join(TERMS) + " |",
              "|---|---|---|---|---|" + "---|" * len(TERMS),
              _row("file's gains, evaluation", train_base), _row("file's gains, held-out", held.get(BASE))]
    for r in picks:
        if r["number"] == BASE:
            lines += ["", "No trial beats the file's own gains on the evaluation set: best.toml keeps them."]
            continue
        lines += [_row(f"trial {r['number']}, evaluation", r), _row(f"trial {r['number']}, held-out",
                                                                   held.get(r["number"]))]
    lines += list(kinds)
    if not picks:
        lines += ["", "No trial is feasible: widen the ranges, loosen the constraints, or give more trials."]
    if importances:
        lines += ["", "## Parameter importances (PED-ANOVA over the feasible trials)", "",
                  "| field | importance |", "|---|---|"] + [f"| `{k}` | {v:.3f} |" for k, v in importances.items()]
    lines += ["", "## Figures", "", "![history](figures/history.png)", "", "![trade-off](figures/trade_off.png)"]
    if importances:
        lines += ["", "![importances](figures/importances.png)"]
    lines += ["", "![held-out](figures/held_out.png)", "", f"Wall time of this command: {wall:.1f} s.", ""]
    return "\n".join(lines)


def _evaluate(tune, store, ev, jobs: list[tuple], got: dict) -> None:
    """got[(label, held_out)]: each job's (label, held_out, campaign, params) result, run where missing."""
    from dftc.studies.tune.trials import result_of
    todo, params_of = [], {}
    for label, held_out, c, params in jobs:
        key = (label, held_out)
        params_of[key] = params
        got[key] = store.result(label, held_out)
        if got[key] is None:
            todo.append((key, c, store.trial_dir(label, held_out)))

    def finish(key, c, s):
        got[key] = result_of(tune, c, s, key[0], params_of[key])
        store.write_result(key[0], got[key], key[1])

    ev.run(todo, finish)


def write_outputs(tune, store, study, results: list[dict], ev, log=None, wall: float = 0.0) -> dict:
    from dftc.studies.tune.trials import trial_campaign
    got: dict = {}
    _evaluate(tune, store, ev, [(BASE, False, trial_campaign(tune.campaign, BASE, {}), {})], got)
    picks = chosen(tune, results, got[(BASE, False)])
    _evaluate(tune, store, ev, [(BASE, True, trial_campaign(tune.held_out, BASE, {}), {})]
              + [(r["number"], True, trial_campaign(tune.held_out, r["number"], r["params"]), r["params"])
                 for r in picks if r["number"] != BASE], got)
    held = {k[0]: v for k, v in got.items() if k[1]}
    imp = st.importances(study, tune, results)
    figs = store.dir / "figures"
    if results:
        plots.history(results, figs / "history.png")
        pair = tune.objectives[:2] if tune.multi else ("tracking", "chattering")     # tracking against effort
        plots.trade_off(results, objective.front(results, pair), pair, figs / "trade_off.png")
    if imp:
        plots.importances(imp, figs / "importances.png")
    plots.held_out([("file's gains", got[(BASE, False)], held.get(BASE))]
                   + [(f"trial {r['number']}", r, held.get(r["number"])) for r in picks if r["number"] != BASE],
                   figs / "held_out.png")
    if picks:
        texts = best_scenarios(tune, picks[0]["params"], picks[0]["number"])
        (store.dir / "best").mkdir(exist_ok=True)
        for base, text in texts.items():
            write_text(store.dir / "best" / f"{Path(base).stem}.toml", text)
        write_text(store.dir / "best.toml", texts[tune.campaign.bases[0]])
    summary = {"name": tune.name, "digest": tune.digest(), "trials": results, "chosen": [r["number"] for r in picks],
               "best": picks[0] if picks else None, "file_gains": {"evaluation": got[(BASE, False)],
                                                                   "held_out": held.get(BASE)},
               "held_out": {str(k): v for k, v in held.items()}, "importances": imp}
    write_text(store.dir / "results.json", json.dumps(summary, indent=1) + "\n")
    write_text(store.dir / "report.md", markdown(tune, results, picks, got[(BASE, False)], held, imp, wall,
                                                 by_kind(tune, store, picks)))
    st.export_journal(study, store.dir / "study.journal")
    return summary
