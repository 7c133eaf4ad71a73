"""ROBUSTNESS.md's section after tuning: the verdict's claims judged with the study gains and with the
shipped tuned gains on the same held-out seeds (study "tuned"), the tuned dftc's fault-free hours
(study "false_alarm_tuned") and the variants side by side."""
from __future__ import annotations

from dftc.studies.evaluation_cases import DETECTION_GOAL
from dftc.studies.robustness_cases import CONTROLLERS, FALSE_ALARM_BASE, GAINS, TUNED_LEVELS
from dftc.studies.robustness_format import _g, _pct, _q, _Study, _table
from dftc.studies.robustness_stats import share, summarize
from dftc.studies.robustness_verdicts import _passes_detection, verdicts
from dftc.studies.tuned_gains import variant_name


def gains_view(doc: dict, gains: str) -> _Study:
    """The study "tuned" rows of ``gains`` as a main study of their own, for verdicts(): with the tuned
    gains, the false-alarm claim reads the tuned dftc's fault-free runs on FALSE_ALARM_BASE; with the
    study gains, the main false-alarm study's."""
    rows = [{**r, "study": "main"} for r in doc["rows"] if r["study"] == "tuned" and r["gains"] == gains]
    if gains == "tuned":
        rows += [{**r, "study": "false_alarm"} for r in doc["rows"]
                 if r["study"] == "false_alarm_tuned" and r["scenario"] == FALSE_ALARM_BASE]
    else:
        rows += [r for r in doc["rows"] if r["study"] == "false_alarm"]
    return _Study({"meta": doc["meta"], "summary": summarize(rows), "rows": rows})


def _seeds(rows) -> str:
    s = sorted({r["seed"] for r in rows})
    return "—" if not s else (str(s[0]) if len(s) == 1 else f"{s[0]}–{s[-1]}")


def after_tuning(doc: dict) -> list[str]:
    tuned_rows = [r for r in doc["rows"] if r["study"] == "tuned"]
    if not tuned_rows:
        return []
    views = {g: gains_view(doc, g) for g in GAINS}
    v = {g: verdicts(views[g]) for g in GAINS}
    survive = {g: sum(1 for x in v[g] if x["verdict"] == "survives") for g in GAINS}
    arms = list(dict.fromkeys(r["scenario"] for r in tuned_rows))
    body = [[a["source"], a["claim"], a["measured"], f"**{a['verdict']}**", b["measured"], f"**{b['verdict']}**"]
            for a, b in zip(v["study"], v["tuned"])]
    where = doc["meta"].get("tuned_gains", "src/dftc/tuned")
    used = {variant_name(r["scenario"], r["controller"], r["observer"]) for r in tuned_rows}
    none = sorted(used & set(doc["meta"].get("untuned", [])))
    fallback = ([f"No trial of {len(none)} variants' tunes was feasible ({where}/untuned.json); their \"tuned\" "
                 f"rows run the study gains: {', '.join(none)}.", ""] if none else [])
    out = ["## After tuning", "",
           f"The verdict's claims on {', '.join(arms)} alone, seeds {_seeds(tuned_rows)} (no tune saw them: the "
           "tunes of docs/TUNING.md trained on seeds 1 and 2 of 3 s runs), every controller at every observer "
           f"level, with the study gains and with the tuned gains ({where}/<arm>__<controller>__<observer>.toml, "
           "written by make tuning: the best trial of each variant's tune; the controller, observer, baseline "
           "and fdi margin and filter fields of that file replace the run's). The false-alarm claim reads, for "
           f"the study gains, the fault-free hours above (seeds 1–{doc['meta']['plan']['seeds']}), and for the "
           f"tuned gains the tuned dftc's on {FALSE_ALARM_BASE} (below).", "",
           f"Study gains: {survive['study']} of {len(v['study'])} claims survive; tuned gains: "
           f"{survive['tuned']} of {len(v['tuned'])}.", "", *fallback,
           *_table(["source", "claim", "study gains: measured", "verdict", "tuned gains: measured", "verdict"], body),
           "", *_false_alarms_tuned(doc), *_side_by_side(views, arms)]
    return out


def _false_alarms_tuned(doc: dict) -> list[str]:
    rows = doc["summary"].get("false_alarm_tuned", [])
    if not rows:
        return []
    fa = [r for r in doc["rows"] if r["study"] == "false_alarm_tuned"]
    head = ["arm", "observer", "runs", "judged", "diverged", "monitored [h]", "alarm episodes", "per hour",
            "95 % interval [1/h]"]
    body = [[r["scenario"], r["observer"], str(r["runs"]), str(r["judged"]), str(r["diverged"]), _g(r["hours"]),
             str(r["episodes"]), _g(r["rate_per_hour"]),
             "—" if r["interval"][0] is None else f"{_g(r['interval'][0])}–{_g(r['interval'][1])}"] for r in rows]
    return ["### False alarms with the tuned gains", "",
            f"dftc with its tuned gains, fault-free, per arm and observer level: seeds {_seeds(fa)}, several noise "
            "realisations each, every run judged against its seed's calibration runs (as in the section on false "
            "alarms above).", "", *_table(head, body), ""]


def _side_by_side(views: dict, arms: list) -> list[str]:
    out = ["### Every variant, study gains against tuned gains", "",
           "Per variant and gains: the share of the seeds that diverged; median (90th percentile) of the NRMSE and "
           "of the tracking errors; the share of faults detected and isolated on their joint, and of those within "
           f"{DETECTION_GOAL * 1000:g} ms of the onset without a false alarm.", ""]
    head = ["controller", "observer", "gains", "diverged", "NRMSE", "detected & isolated",
            f"within {DETECTION_GOAL * 1000:g} ms", "faulty joint error [rad]", "worst joint error [rad]"]
    for arm in arms:
        body = []
        for c in CONTROLLERS:
            for lv in TUNED_LEVELS:
                for g in GAINS:
                    r = views[g].main.get((arm, c, lv))
                    if r is None:
                        continue
                    runs = views[g].runs("main", scenario=arm, controller=c, observer=lv)
                    fast = share(_passes_detection(x) for x in runs) if any(x["calibrated"] for x in runs) else None
                    body.append([c, lv, g, _pct(r["diverged"]), _q(r["nrmse"]), _pct(r["detected_isolated"]),
                                 _pct(fast), _q(r["tracking_faulty"]), _q(r["tracking_worst"])])
        out += [f"#### {arm}", "", *_table(head, body), ""]
    return out
