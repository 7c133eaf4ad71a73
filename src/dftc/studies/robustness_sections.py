"""The sections of ROBUSTNESS.md after the verdict: what is measured, the practical regime at 1 kHz,
false alarms, the RBF networks, the sweeps, the diagnosis and the per-scenario tables."""
from __future__ import annotations

from dftc.studies.robustness_cases import CONTROLLERS, FALSE_ALARM_BASE, LEVELS, SWEEP_BASE
from dftc.studies.robustness_format import PASS_SHARE, SAME_WITHIN, _change, _compare, _g, _pct, _q, _Study, _table


def _header(st: _Study) -> list[str]:
    m, p = st.meta, st.meta["plan"]
    mins = m["wall_time_s"] / 60.0
    threads = "as many threads as cores" if m["threads"] is None else f"{m['threads']} threads"
    return [
        "# Robustness: the scheme under the realistic preset",
        "",
        f"Regenerate with `{m['command']}` (`dftc robustness --out out/robustness --docs docs`); every row is in "
        "out/robustness/robustness.json, and every number here is computed from those rows "
        "(dftc/studies/robustness_doc.py). Compare docs/EVALUATION.md: the same variants in the ideal world, one run each.",
        "",
        f"Every run uses `preset = \"realistic\"` (docs/REALISM.md) with `simulation.control_period = "
        f"{m['control_period']:g}` s written explicitly (the paper files write 1e-4 s) and dt = {m['dt']:g} s. "
        f"Seeds 1–{p['seeds']} per variant (top-level `seed`: one arm realisation and one noise realisation each). "
        f"Every judged run is judged by FDI against the thresholds of its own {m['calibration_runs']} fault-free "
        f"calibration runs: the same seed, run numbers 1–{m['calibration_runs']}, never the run's own noise "
        "(reproduce.fault_free_runs); identical calibration runs of different scenarios are simulated once.",
        "",
        f"{m['runs_simulated']} runs simulated ({m['calibration_runs_simulated']} calibration, "
        f"{m['judged_runs_simulated']} judged; {m['rows']} rows) in {mins:.1f} min of wall time "
        f"({m['cpu_time_s'] / 60.0:.1f} min of CPU time) on {m['cpu']} ({threads}); {m['platform']}, "
        f"Python {m['python']}.",
        "",
    ]


def _definitions(st: _Study) -> list[str]:
    g = ", ".join(f"{k.split('.')[1]} = {v:g}" for k, v in st.meta["study_gains"].items())
    f = st.meta["fdi"]
    return [
        "## What is measured",
        "",
        "- Variants: every observer level (local, torque_sensor, model_based) × the controllers dftc and dftc_nocomp "
        "(regime practical) and the baselines pid, smc and computed_torque (dftc/studies/regimes.py `variant`).",
        f"- DFTC gains: the practical regime plus {g} (dftc/studies/robustness.py `STUDY_GAINS`): the practical regime "
        "as it is diverges at 1 kHz (next section).",
        "- NRMSE: the faulty joint's RMS(f̂ − f) / RMS(f) over its post window [onset + 1 s, end] "
        "(dftc/analysis/metrics.py `fault_estimate_nrmse`).",
        "- Tracking error: RMS(q_d − q) from the fault's onset to the end, of the faulty joint and of the "
        "worst joint [rad].",
        f"- FDI (dftc/analysis/fdi.py): thresholds = {f['margin']:g} × the largest low-passed residual of the calibration "
        f"runs after {f['arm_after']:g} s, at least {f['floor']:g} N m. *Detected and isolated*: the faulty joint "
        "alarms after its onset and is the first joint to alarm, in a run that completed (a diverged run counts "
        "as missed). The detection delay's quantiles are over the runs that detected.",
        "- Quantiles: median (90th percentile) over the seeds whose run completed; shares over all seeds.",
        "",
    ]


def _practical_as_is(st: _Study) -> list[str]:
    rows = st.s["practical_as_is"]
    if not rows:
        return []
    n_seeds = max(r["runs"] for r in rows)
    head = ["scenario", *(f"{lv}: diverged (median time)" for lv in LEVELS),
            *(f"{lv}, study gains: diverged" for lv in LEVELS)]
    by = {(r["scenario"], r["observer"]): r for r in rows}
    body = []
    for s in st.scenarios:
        cells = [s]
        for lv in LEVELS:
            r = by.get((s, lv))
            t = r["divergence_time"]["median"] if r else None
            cells.append("—" if r is None else f"{_pct(r['diverged'])} ({_g(t)} s)" if t is not None
                         else _pct(r["diverged"]))
        cells += [_pct(st.m(s, "dftc", lv, "diverged")) for lv in LEVELS]
        body.append(cells)
    total = sum(r["runs"] for r in rows)
    div = sum(round(r["diverged"] * r["runs"]) for r in rows)
    return ["## The practical regime at 1 kHz", "",
            f"dftc with the practical regime's gains unchanged (dftc/studies/regimes.py `PRACTICAL`), seeds 1–{n_seeds}: "
            f"{div} of {total} runs diverge. With the study gains, the share of dftc's {st.meta['plan']['seeds']} "
            "seeds that diverge (main study):", "", *_table(head, body), ""]


def _scenario_tables(st: _Study) -> list[str]:
    out = ["## Results per scenario", "",
           "Per variant: the share of the seeds that diverged, median (90th percentile) of the fault-estimate "
           "NRMSE, the detection delay and the tracking errors, the share of faults detected and isolated on "
           "their joint, and the share of completed runs with a false alarm.", ""]
    head = ["controller", "observer", "diverged", "NRMSE", "detection delay [s]", "detected & isolated",
            "faulty joint error [rad]", "worst joint error [rad]", "runs with false alarms"]
    for s in st.scenarios:
        body = []
        for c in CONTROLLERS:
            for lv in LEVELS:
                r = st.main.get((s, c, lv))
                if r is None:
                    continue
                body.append([c, lv, _pct(r["diverged"]), _q(r["nrmse"]), _q(r["detection_delay"]),
                             _pct(r["detected_isolated"]), _q(r["tracking_faulty"]), _q(r["tracking_worst"]),
                             _pct(r["any_false_alarm"])])
        out += [f"### {s}", "", *_table(head, body), ""]
    return out


def _false_alarms(st: _Study) -> list[str]:
    rows = st.s["false_alarm"]
    if not rows:
        return []
    head = ["observer", "runs", "judged", "diverged", "monitored [h]", "alarm episodes", "per hour",
            "95 % interval [1/h]", "runs with an alarm"]
    body = [[r["observer"], str(r["runs"]), str(r["judged"]), str(r["diverged"]), _g(r["hours"]),
             str(r["episodes"]), _g(r["rate_per_hour"]),
             "—" if r["interval"][0] is None else f"{_g(r['interval'][0])}–{_g(r['interval'][1])}",
             _pct(r["any_false_alarm"])] for r in rows]
    fa = [r for r in st.rows if r["study"] == "false_alarm"]
    seeds = sorted({r["seed"] for r in fa})
    runs = sorted({r["run"] for r in fa})
    k = st.meta["calibration_runs"]
    return ["## False alarms in fault-free operation", "",
            f"{FALSE_ALARM_BASE} without its fault, dftc, per observer level: seeds {seeds[0]}–{seeds[-1]} (those "
            f"of the main study), {len(runs)} noise realisation{'s' if len(runs) != 1 else ''} each (run numbers "
            f"{_runs(runs)}), every run judged against its seed's {k} calibration runs (run numbers 1–{k}): the "
            "thresholds that judge the seed's faulty runs, never calibrated on the judged run's noise. Rate = "
            "alarm episodes / monitored hours (from fdi.arm_after on) over the runs that completed and were "
            "calibrated, with the exact Poisson interval (chi-squared). The interval treats every episode as "
            f"independent; the runs share {len(seeds)} arm realisations, so it is optimistic. A diverged run (or "
            "one whose calibration diverged) is not judged.", "", *_table(head, body), ""]


def _runs(runs: list[int]) -> str:
    """Run numbers as ranges: 0, 6–14."""
    parts, start = [], None
    for i, r in enumerate(runs):
        if start is None:
            start = r
        if i + 1 == len(runs) or runs[i + 1] != r + 1:
            parts.append(str(start) if start == r else f"{start}–{r}")
            start = None
    return ", ".join(parts)


def _adaptation(st: _Study) -> list[str]:
    rows = st.s["adaptation"]
    if not rows:
        return []
    by = {(r["scenario"], r["adaptation"]): r for r in rows}
    names = list(dict.fromkeys(r["scenario"] for r in rows))
    head = ["scenario", "learning", "diverged", "NRMSE", "faulty joint error [rad]", "worst joint error [rad]"]
    body = [[s, "on" if a else "off (rates 0)", _pct(by[(s, a)]["diverged"]), _q(by[(s, a)]["nrmse"]),
             _q(by[(s, a)]["tracking_faulty"]), _q(by[(s, a)]["tracking_worst"])]
            for s in names for a in (True, False) if (s, a) in by]
    lines = []
    effects = []
    for s in names:
        on, off = by.get((s, True)), by.get((s, False))
        if not on or not off:
            continue
        parts = []
        for key, what in (("nrmse", "fault-estimate NRMSE"), ("tracking_faulty", "faulty joint's error"),
                          ("tracking_worst", "worst joint's error")):
            a, b = on[key]["median"], off[key]["median"]
            word = _compare(a, b)
            effects.append(word)
            parts.append(f"the median {what} is {word} with learning on ({_g(a)} against {_g(b)}, "
                         f"{_change(a, b)})")
        lines.append(f"- {s}: " + "; ".join(parts) + ".")
    if effects and all(e == "lower" for e in effects):
        summary = "The networks' learning lowers every median here: under this mismatch they earn their place."
    elif effects and all(e == "the same" for e in effects):
        summary = (f"Every median is within {SAME_WITHIN:.0%} with learning on and off: under this mismatch the "
                   "networks' learning buys nothing measurable; the estimates and the tracking come from the "
                   "observer's and the controller's fixed terms.")
    elif effects and all(e == "higher" for e in effects):
        summary = ("Every median is higher with learning on: under this mismatch the networks' learning makes the "
                   "fault estimate and the tracking worse, and the scheme does better with every rate at 0.")
    elif effects and all(e in ("higher", "the same") for e in effects):
        summary = "No median is lower with learning on: under this mismatch the networks' learning does not help."
    else:
        summary = "The effect is mixed: learning lowers some medians and not others (above)."
    return ["## What the RBF networks do", "",
            "dftc at the local level on the paper's configurations, the networks learning (the scenario's rates) "
            "against every learning rate at 0 (observer eta_f, eta_g, eta_p; controller eta_f, eta_g, eta_p): "
            "the paper's networks (Eqs 11–12, 42–43, 55–57) exist to learn the unknown f_i and g_i, which the "
            "realistic preset makes unknown.", "", *_table(head, body), "", *lines, "", summary, ""]


def _sweeps(st: _Study, image_prefix: str) -> list[str]:
    out = ["## Where each observer level breaks down", "",
           f"dftc on {SWEEP_BASE}, seeds 1–{st.meta['plan']['sweep_seeds']} per point and level: (1) the torque "
           "sensor's noise (sensors.torque_noise, the preset's other figures kept), (2) the model's mismatch: the "
           "preset's mass, inertia, rotor-inertia, centre-of-mass and friction spreads and its payload mass times "
           f"a factor (relative spreads capped at {st.meta['spread_cap']:g}; the Stribeck term stays). A level "
           f"*holds* at a point where at least {_pct(PASS_SHARE)} of the faults are detected and isolated on their "
           "joint and no run diverges.", "",
           f"![sweeps]({image_prefix}robustness_sweeps.png)", ""]
    for study, label, unit in (("noise_sweep", "torque noise", "N m RMS"), ("mismatch_sweep", "mismatch", "×")):
        rows = st.s[study]
        points = sorted({r["point"] for r in rows})
        by = {(r["point"], r["observer"]): r for r in rows}
        head = [f"{label} [{unit}]", *(f"{lv}: NRMSE / detected / diverged" for lv in LEVELS)]
        body = [[_g(p), *(f"{_g(by[(p, lv)]['nrmse']['median'])} / {_pct(by[(p, lv)]['detected_isolated'])} / "
                          f"{_pct(by[(p, lv)]['diverged'])}" if (p, lv) in by else "—" for lv in LEVELS)]
                for p in points]
        out += [*_table(head, body), ""]
        out += _breakdown(rows, label, unit)
    d = {r["case"]: r for r in st.s["diagnosis"] if (r["scenario"], r["controller"], r["observer"]) ==
         (SWEEP_BASE, "dftc", "torque_sensor")}
    if "no payload" in d and "as the preset" in d:
        a, b = d["as the preset"]["nrmse"]["median"], d["no payload"]["nrmse"]["median"]
        if _compare(b, a) == "higher":
            out += [f"The factor scales the payload too, so at 0 the arm carries none. Without the payload alone "
                    f"(the preset otherwise; next section) dftc's median torque-sensor NRMSE on {SWEEP_BASE} rises "
                    f"from {_g(a)} to {_g(b)}, so the factor-0 point measures the lighter arm as much as the exact "
                    "model.", ""]
    mm = st.meta["mismatch"]
    if mm:
        top = max(mm, key=float)
        vals = ", ".join(f"{k.split('.')[1]} {v:g}" for k, v in mm[top].items())
        out += [f"At the largest factor ({_g(float(top))}) the model's spreads are: {vals}.", ""]
    return out


def _breakdown(rows, label, unit) -> list[str]:
    """Per level, the sweep points where it holds (at least PASS_SHARE of the faults detected and isolated,
    no run diverged) and those where it fails."""
    lines = []
    for lv in LEVELS:
        mine = sorted((r for r in rows if r["observer"] == lv), key=lambda r: r["point"])
        if not mine:
            continue
        bad = [r for r in mine if (r["detected_isolated"] or 0.0) < PASS_SHARE or r["diverged"]]
        good = [r for r in mine if r not in bad]
        at = lambda rs: ", ".join(_g(r["point"]) for r in rs) + f" {unit}"      # noqa: E731
        if not bad:
            lines.append(f"- {lv}: holds at every {label} here ({at(mine)}).")
        elif not good:
            best = max((r["detected_isolated"] or 0.0) for r in mine)
            div = sorted(r["diverged"] for r in mine)
            spread = _pct(div[0]) if div[0] == div[-1] else f"{_pct(div[0])}–{_pct(div[-1])}"
            lines.append(f"- {lv}: fails at every {label} here (at best {_pct(best)} detected and isolated; "
                         f"{spread} of the runs diverged).")
        else:
            why = ", ".join(f"{_g(r['point'])}: {_pct(r['detected_isolated'])} detected and isolated"
                            + (f", {_pct(r['diverged'])} diverged" if r["diverged"] else "") for r in bad)
            lines.append(f"- {lv}: holds at {at(good)}; fails at {at(bad)} ({why}).")
    return [*lines, ""] if lines else []


def _diagnosis(st: _Study) -> list[str]:
    rows = st.s["diagnosis"]
    if not rows:
        return []
    cases = list(dict.fromkeys(r["case"] for r in rows))
    variants = list(dict.fromkeys((r["scenario"], r["controller"], r["observer"]) for r in rows))
    by = {(r["scenario"], r["controller"], r["observer"], r["case"]): r for r in rows}
    head = ["scenario", "controller", "observer", *cases]
    body = []
    for v in variants:
        body.append([*v, *(f"{_g(by[(*v, c)]['nrmse']['median'])} / {_g(by[(*v, c)]['tracking_worst']['median'])}"
                           f" / {_pct(by[(*v, c)]['diverged'])}" if (*v, c) in by else "—" for c in cases)])
    n = max(r["runs"] for r in rows)
    lines = []
    for v in variants:
        base = by.get((*v, cases[0]))
        if base and base["diverged"] and base["diverged"] >= 0.5:
            cured = [c for c in cases[1:] if (*v, c) in by and by[(*v, c)]["diverged"] == 0.0]
            lines.append(f"- {' '.join(v)} diverges in {_pct(base['diverged'])} of these seeds; "
                         + (f"it completes every run with: {', '.join(cured)}." if cured else
                            "no part removed, nor the preset off, makes it complete every run."))
        elif base and base["nrmse"]["median"] is not None:
            parts = []
            for key, what in (("nrmse", "NRMSE"), ("tracking_worst", "worst joint's error")):
                med = {c: by[(*v, c)][key]["median"] for c in cases[1:]
                       if (*v, c) in by and by[(*v, c)][key]["median"] is not None}
                x0 = base[key]["median"]
                if not med or x0 is None:
                    continue
                lo, hi = min(med, key=med.get), max(med, key=med.get)
                moves = []
                if _compare(med[lo], x0) == "lower":
                    moves.append(f"falls most with {lo} ({_g(med[lo])})")
                if _compare(med[hi], x0) == "higher":
                    moves.append(f"rises most with {hi} ({_g(med[hi])})")
                parts.append(f"median {what} {_g(x0)}" + (", " + " and ".join(moves) if moves else
                                                          f", within {SAME_WITHIN:.0%} in every case"))
            dv = [c for c in cases[1:] if (*v, c) in by and by[(*v, c)]["diverged"]]
            if dv:
                parts.append("it diverges with " + ", ".join(f"{c} ({_pct(by[(*v, c)]['diverged'])})" for c in dv))
            lines.append(f"- {' '.join(v)}: " + "; ".join(parts) + ".")
    return ["## What limits each variant", "",
            f"Seeds 1–{n}, one part of the preset removed at a time (dftc/studies/robustness_cases.py "
            "`DIAGNOSIS_CASES`), and two control rows at the same 1 kHz rate and gains: *every part removed* (all "
            "of those parts together; the torque sensor's noise, resolution and bias stay) and *preset off* "
            "(`preset = \"ideal\"`): median NRMSE / median worst-joint tracking error [rad] / share diverged. "
            "Diagnosed: dftc at every level on the paper's configurations, and any variant there that diverges "
            "in most seeds.", "",
            *_table(head, body), "", *lines, ""]

