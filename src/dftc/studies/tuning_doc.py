"""docs/TUNING.md from DIR/tuning.json (studies/tuning_study.py), and the tuned scenario files."""
from __future__ import annotations

import shutil
from pathlib import Path

from dftc.io.atomic import write_text
from dftc.studies.tuned_gains import TUNED_DIR, variant_name, write_untuned

GAINS = ("paper", "study", "tuned")


def listed(values) -> str:
    """Magnitudes in words: "8, 16 and 64"."""
    v = [f"{x:g}" for x in values]
    return v[0] if len(v) == 1 else f"{', '.join(v[:-1])} and {v[-1]}"


def _pct(share: dict) -> str:
    if not share or share["n"] == 0:
        return "–"
    lo, hi = share["interval"]
    return f"{100 * share['rate']:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}] (n {share['n']})"


def _fa(fa: dict) -> str:
    if not fa or not fa["hours"]:
        return "–"
    lo, hi = fa["interval"]
    return f"{fa['episodes']} in {fa['hours'] * 60:.1f} min (≤ {hi:.3g} /h)"


def _q(q: dict, fmt: str = ".3g") -> str:
    return "–" if not q or q["median"] is None else format(q["median"], fmt)


def _within(rates: dict) -> str:
    d = rates["detection_delay"]
    return "–" if not d or d["n"] == 0 else f"p90 {d['p90'] * 1e3:.0f} ms"


def table(rows: list[dict], arm: str) -> list[str]:
    out = ["| controller | observer | gains | recovered | detected | isolated | delay | false alarms | "
           "recovery error [rad] | estimate NRMSE |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["arm"] != arm:
            continue
        for g in GAINS:
            h = r["held_out"].get(g)
            if h is None:
                continue
            out.append(f"| {r['controller']} | {r['observer']} | {g} | {_pct(h['recovery'])} | {_pct(h['detection'])} | "
                       f"{_pct(h['isolation'])} | {_within(h)} | {_fa(h['false_alarms'])} | "
                       f"{_q(h['recovery_error'])} | {_q(h['estimate_nrmse'])} |")
    return out


def _row(rows, arm, controller, observer):
    return next((r for r in rows if (r["arm"], r["controller"], r["observer"]) == (arm, controller, observer)), None)


def _by_kind(row: dict, gains: str) -> str:
    """"; by kind: bias 90 % of 60 (a perfect estimate: at most 95 %), ..." (empty without the rows)."""
    kinds = row.get("within_50ms_by_kind", {}).get(gains)
    if not kinds:
        return ""
    cells = []
    for kind, w in kinds.items():
        share = f"{100 * w['successes'] / w['n']:.0f} %" if w["n"] else "–"
        bound = "" if w["reachable"] is None else f" (a perfect estimate: at most {100 * w['reachable']:.0f} %)"
        cells.append(f"{kind} {share} of {w['n']}{bound}")
    return "; by kind: " + ", ".join(cells)


def shipped_gains(row: dict | None) -> tuple[str | None, str]:
    """The gains a variant's consumers run ("tuned", or "study" where no trial was feasible: the
    tuned set has no file of it) and a note saying which (None without the row)."""
    if not row:
        return None, ""
    if row["held_out"].get("tuned"):
        return "tuned", ""
    return ("study", " (no feasible trial: the study gains)") if row["held_out"].get("study") else (None, "")


def best_tracking(row: dict | None) -> tuple[str | None, str]:
    """Of a variant's study and tuned gains, those with the smaller median recovery error on the
    held-out set, and a note naming them: a tune held to no false alarm can track worse than the
    study gains, and a comparison of two variants is fair only at the best of each."""
    if not row:
        return None, ""
    def err(g):
        e = row["held_out"][g]["recovery_error"]["median"]
        return float("inf") if e is None else e
    have = [g for g in ("tuned", "study") if row["held_out"].get(g)]
    if not have:
        return None, ""
    g = min(have, key=err)
    return g, f" ({g} gains)"


def goals(rows: list[dict]) -> list[str]:
    """The issue's goals, each judged on the held-out rows of the gains the tuned set ships (the
    study gains where no trial was feasible, said in the row)."""
    from dftc.studies.campaign.summary import wilson
    out = ["## Goals, on the held-out set with the tuned gains", "",
           "| goal | arm | measured | met |", "|---|---|---|---|"]
    for arm in dict.fromkeys(r["arm"] for r in rows):
        ts = _row(rows, arm, "dftc", "torque_sensor")
        g, note = shipped_gains(ts)
        h = g and ts["held_out"][g]
        if h:
            w = ts["within_50ms"][g]
            lo, hi = wilson(w["successes"], w["n"])
            rate = w["successes"] / w["n"] if w["n"] else 0.0
            out.append(f"| dftc, torque sensor: detects and isolates ≥ 95 % of faults within 50 ms | {arm} | "
                       f"{100 * rate:.0f} % [{100 * (lo or 0):.0f}, {100 * (hi or 0):.0f}] of {w['n']} "
                       f"(any delay: {_pct(h['isolation'])}){_by_kind(ts, g)}{note} | "
                       f"{'yes' if rate >= 0.95 else 'no'} |")
            rec = h["recovery"]
            out.append(f"| dftc, torque sensor: recovers ≥ 90 % of faults up to 64 N m | {arm} | {_pct(rec)}{note} | "
                       f"{'yes' if rec['rate'] is not None and rec['rate'] >= 0.9 else 'no'} |")
            fa = h["false_alarms_fault_free"]
            out.append(f"| dftc, torque sensor: no false alarm in ≥ 1 monitored fault-free hour | {arm} | "
                       f"{fa['episodes']} in {fa['hours'] * 60:.1f} min monitored{note} | "
                       f"{'not shown (less than an hour monitored)' if fa['hours'] < 1 else ('yes' if fa['episodes'] == 0 else 'no')} |")
        loc, noc = _row(rows, arm, "dftc", "local"), _row(rows, arm, "dftc_nocomp", "local")
        (ga, na), (gb, nb) = best_tracking(loc), best_tracking(noc)
        if ga and gb:
            a, b = loc["held_out"][ga], noc["held_out"][gb]
            ea, eb = a["recovery_error"]["median"], b["recovery_error"]["median"]
            better = ea is not None and eb is not None and ea < eb
            gt, _ = best_tracking(_row(rows, arm, "dftc", "truth"))
            bound = gt and _row(rows, arm, "dftc", "truth")["held_out"][gt]
            out.append(f"| dftc at the local level tracks better than dftc_nocomp at the local level (median recovery "
                       f"error, each with the better of its study and tuned gains) | {arm} | {_q(a['recovery_error'])}{na} against {_q(b['recovery_error'])} rad{nb}; "
                       f"recovered {_pct(a['recovery'])} against {_pct(b['recovery'])}; the local estimate's NRMSE "
                       f"{_q(a['estimate_nrmse'])}"
                       + (f"; with the true fault (level truth, {gt}) {_q(bound['recovery_error'])} rad, recovered "
                          f"{_pct(bound['recovery'])}" if bound else "") + f" | {'yes' if better else 'no'} |")
    return out + [""]


def write_doc(doc: dict, out: Path, docs: Path, tuned: Path | None = None) -> None:
    """docs/TUNING.md, and each variant's best.toml into ``tuned`` (default: the package's tuned/, which
    make robustness and make campaign take)."""
    rows = doc["variants"]
    tuned = Path(tuned or TUNED_DIR)
    tuned.mkdir(parents=True, exist_ok=True)
    Path(docs).mkdir(parents=True, exist_ok=True)
    none, names = [], []
    for r in rows:
        name = variant_name(r["arm"], r["controller"], r["observer"])
        src = out / name / "best.toml"
        names.append(name)
        if r["best"] is not None and src.is_file():
            shutil.copyfile(src, tuned / f"{name}.toml")
        else:
            none.append(name)
    write_untuned(none, names, tuned)
    work = sum(r.get("worker_s", 0.0) for r in rows)
    lines = ["# Tuning: the gains found by `dftc tune`, against the paper's and the study's, on held-out seeds", "",
             "Generated by `make tuning` (`dftc tuning --out out/tuning --docs docs`; src/dftc/studies/tuning_study.py "
             "says what it runs). Every controller with every observer level, on configurations A and B under the "
             f"realistic preset at a 1 kHz control period, is tuned by TPE with the same budget: {doc['trials']} "
             f"trials in generations of {doc['generation']}, each trial the evaluation set (seeds 1 and 2, with and "
             f"without the 1 kg payload, fault-free runs and bias faults of {listed(doc['faults']['train']['bias'])} N m on every "
             "joint, 3 s runs "
             "with the fault at 1.5 s, each judged against 5 fault-free calibration runs). The tuned fields: the "
             "controller's gains, the observer's, and the detection margin and filter (src/dftc/studies/"
             "tuning_study.py PARAMS); the objective is the default weighted sum of docs/TUNING_FILES.md under "
             "no divergence and no false alarm in any run: none in the fault-free runs, and none on a healthy joint "
             "(or on the faulty one before its onset) in the faulty runs, where an alarm flags the wrong module.", "",
             "Every row below is on the **held-out set**, which no tune saw: seeds 21 to 25, with and without the "
             f"payload, fault-free runs and bias faults of {listed(doc['faults']['held_out']['bias'])} N m and an incipient fault "
             f"of {listed(doc['faults']['held_out']['incipient'])} N m (1 s ramp) on "
             "every joint. Gains: **paper**, the shipped file in the printed regime (DFTC controllers only); "
             "**study**, campaign_paper's gains (the practical regime with k2 = 20, mu = 20, rho2 = 2, eta_g = 0; "
             "the baselines' own defaults); **tuned**, the best feasible trial (its file: src/dftc/tuned/<arm>__"
             "<controller>__<observer>.toml, which `dftc run` runs, and make robustness and a campaign's axis gains "
             "take; a variant with no feasible trial has none, src/dftc/tuned/untuned.json lists it, and "
             "those consumers run its study gains). Rates with 95 % Wilson intervals; false alarms "
             "over the monitored time of all runs (healthy joints of faulty runs included) with the exact Poisson "
             "upper bound; the detection delay's 90th percentile over the detected faults; medians otherwise.",
             "", f"Cost: {work / 60:.0f} min of worker time for all the tunes and held-out runs together (the chunks' "
             "wall times in their timing parts), on 2 worker processes about half of it in wall time on this machine.",
             ""]
    lines += goals(rows)
    for arm in dict.fromkeys(r["arm"] for r in rows):
        lines += [f"## {arm}", ""] + table(rows, arm) + [""]
    lines += ["## Trials", "", "| arm | controller | observer | feasible trials | best objective (evaluation) | "
              "held-out objective, study → tuned |", "|---|---|---|---|---|---|"]
    for r in rows:
        b = r["best"]
        s, t = r["objective"]["study"], r["objective"]["tuned"]
        lines.append(f"| {r['arm']} | {r['controller']} | {r['observer']} | {r['feasible']} of {r['trials']} | "
                     f"{b['objective']:.3g} |" if b else f"| {r['arm']} | {r['controller']} | {r['observer']} | "
                     f"0 of {r['trials']} | – |")
        lines[-1] += f" {'–' if s is None else f'{s:.3g}'} → {'–' if t is None else f'{t:.3g}'} |"
    write_text(docs / "TUNING.md", "\n".join(lines) + "\n")
