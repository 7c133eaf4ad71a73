"""DIR/report.md of a campaign (and docs/CAMPAIGNS.md's summary), generated from summary.json alone.

The headline rates with their intervals, the fault-tolerance envelope, one breakdown table per base
(controller x observer x kind, summed over magnitudes and joints), the heatmaps and the command
that regenerates it. Every number is a value of the summary.
"""
from __future__ import annotations

from pathlib import Path

from dftc.io.atomic import write_text
from dftc.studies.campaign.heatmap import UNITS, figure_plan
from dftc.studies.campaign.model import FAULT_AXES
from dftc.studies.campaign.nulls import explain
from dftc.studies.campaign.summary import STANDARD

ENVELOPE_AXES = ("base", "fault_joint", "fault_kind", "controller", "observer")
TABLE_AXES = ("controller", "observer", "fault_kind")
TITLES = {"base": "base", "fault_joint": "joint", "fault_kind": "kind", "controller": "controller",
          "observer": "observer", "fault_magnitude": "magnitude"}


def _g(x, spec=".3g") -> str:
    return "—" if x is None else format(x, spec)


def _pct(x) -> str:
    """A share in %: whole percent, one decimal where that would round a share strictly between 0 and 1
    to 0 or 100."""
    if x is None:
        return "—"
    s = f"{100.0 * x:.0f}"
    if 0.0 < x < 1.0 and s in ("0", "100"):
        s = f"{100.0 * x:.1f}"
    return f"{s} %"


def _interval(iv, pct=True) -> str:
    lo, hi = iv
    if lo is None:
        return "—"
    if pct:
        return f"{_pct(lo)[:-2]}–{_pct(hi)}"
    return f"{_g(lo)}–{_g(hi)}"


def _per_hour(x) -> str:
    """A rate per hour, or its interval."""
    if isinstance(x, list):
        return "—" if x[0] is None else f"{_interval(x, pct=False)} /h"
    return "—" if x is None else f"{_g(x)} /h"


def _q(stat: dict) -> str:
    return "—" if stat["median"] is None else f"{_g(stat['median'])} ({_g(stat['p90'])})"


def _table(head, body) -> list[str]:
    return ["| " + " | ".join(head) + " |", "|" + "---|" * len(head), *("| " + " | ".join(r) + " |" for r in body)]


def _magnitude(parameter: str | None, m) -> str:
    """'value 8 N m', 'k 0.5'."""
    if m is None:
        return "—"
    unit = UNITS.get(parameter or "", "")
    return " ".join(s for s in (parameter, f"{m:g}", unit) if s)


def _range(parameter: str | None, mags: list) -> str:
    """'value 1 … 32 N m (6)': the mildest and the most severe magnitude and how many were tested."""
    if len(mags) == 1:
        return _magnitude(parameter, mags[0])
    unit = UNITS.get(parameter or "", "")
    return " ".join(s for s in (parameter, f"{mags[0]:g} … {mags[-1]:g}", unit, f"({len(mags)})") if s)


def _value(v) -> str:
    return "—" if v is None else (f"{v:g}" if isinstance(v, float) else str(v))


def _extra_axes(summary: dict, used) -> list[str]:
    return [a for a in summary["axes"] if a not in STANDARD and a not in used]


def _why(rates: dict, metric: str) -> str:
    """Why a median is '—', or in how many runs its metric is null (summary's ``null``)."""
    if "null" not in rates:
        return ""
    return explain(rates["null"][metric], rates["measured"][metric])


def headline(summary: dict) -> list[str]:
    o, rec = summary["overall"], summary.get("recovery", {})
    fa = o["false_alarms"]
    lines = [f"{o['runs']} runs: {o['completed']['n']} completed, {o['diverged']} diverged, "
             f"{o['errored']} could not be built. A run recovers when, from {_g(rec.get('time'))} s after its "
             f"fault's onset to its end, every joint tracks its reference within {_g(rec.get('tolerance'))} rad; "
             "a run that diverged or could not be built does not recover.", ""]
    body = [["recovered", _pct(o["recovery"]["rate"]), _interval(o["recovery"]["interval"]),
             f"{o['recovery']['successes']} of {o['recovery']['n']} runs"],
            ["fault detected", _pct(o["detection"]["rate"]), _interval(o["detection"]["interval"]),
             f"{o['detection']['successes']} of {o['detection']['n']} judged faulty runs"],
            ["isolated on the faulty joint", _pct(o["isolation"]["rate"]), _interval(o["isolation"]["interval"]),
             f"{o['isolation']['successes']} of {o['isolation']['n']} judged faulty runs"],
            ["false alarms, every run", _per_hour(fa["per_hour"]), _per_hour(fa["interval"]),
             f"{fa['episodes']} episode{'' if fa['episodes'] == 1 else 's'} in {_g(fa['hours'])} h monitored "
             f"({fa['runs']} runs)"]]
    ff = o.get("false_alarms_fault_free")
    if ff and ff["runs"]:
        body.append(["false alarms, fault-free runs", _per_hour(ff["per_hour"]), _per_hour(ff["interval"]),
                     f"{ff['episodes']} episode{'' if ff['episodes'] == 1 else 's'} in {_g(ff['hours'])} h "
                     f"monitored ({ff['runs']} runs)"])
    lines += _table(["", "rate", "95 % interval", "of"], body)
    lines += ["", f"Median (90th percentile): detection delay {_q(o['detection_delay'])} s, fault-estimate "
              f"NRMSE {_q(o['estimate_nrmse'])}{_why(o, 'estimate_nrmse')}, recovery error "
              f"{_q(o['recovery_error'])} rad{_why(o, 'recovery_error')}. Intervals: "
              "Wilson score for the rates, exact Poisson (Garwood) for the false alarms."]
    return lines


def _envelope_cell(e: dict) -> str:
    """'≥ 16' (the most severe tested passes), '2 (4: 80 %)' (envelope, first failure: its rate),
    'none (1: 40 %)'; † where a magnitude more severe than the first failure passes again."""
    if not e["has_magnitude"]:
        return f"{'passes' if e['passes'] else 'fails'} {_pct(e['recovery']['rate'])}"
    if e["beyond_range"]:
        return f"≥ {e['envelope']:g}"
    step = next(s for s in e["levels"] if s["magnitude"] == e["first_failure"])
    env = "none" if e["envelope"] is None else f"{e['envelope']:g}"
    return f"{env} ({e['first_failure']:g}: {_pct(step['rate'])})" + ("" if e["monotone"] else " †")


def envelope_section(summary: dict) -> list[str]:
    """Per base, one row per fault kind x joint x observer (x any other varied axis), one column per
    controller, for the kinds with a magnitude and then for those without."""
    level = summary["envelope_level"]
    extra = _extra_axes(summary, ENVELOPE_AXES)
    row_axes = ["fault_kind", "fault_joint", "observer", *extra]
    entries = summary["envelope"]
    controllers = sorted({e["key"]["controller"] for e in entries})
    lines = [f"The envelope of a fault: the most severe magnitude recovered in at least {100 * level:g} % of its "
             "runs (the seeds) with every milder magnitude tested recovered as often too. A cell: the envelope, "
             "then the first failure (the mildest magnitude below the level) and its recovery rate; \"≥\": even "
             "the most severe magnitude tested passes; \"none\": the mildest already fails; †: a magnitude more "
             "severe than the first failure passes again. Faults without a magnitude (and the fault-free runs) "
             "pass or fail as a whole."]
    for base in dict.fromkeys(e["key"]["base"] for e in entries):
        mine = [e for e in entries if e["key"]["base"] == base]
        lines += ["", f"### {base}"]
        for graded in (True, False):
            group = [e for e in mine if e["has_magnitude"] is graded]
            if not group:
                continue
            cells: dict[tuple, dict] = {}
            for e in group:
                cells.setdefault(tuple(e["key"].get(a) for a in row_axes), {})[e["key"]["controller"]] = e
            order = sorted(cells, key=lambda k: tuple((1,) if v is None else (0, v) for v in k))
            body = []
            for k in order:
                row = cells[k]
                first = next(iter(row.values()))
                label = [_value(v) for v in k]
                if graded:
                    label.insert(1, _range(first["parameter"], [s["magnitude"] for s in first["levels"]]))
                body.append([*label, *(_envelope_cell(row[c]) if c in row else "—" for c in controllers)])
            head = [TITLES.get(a, a) for a in row_axes]
            if graded:
                head.insert(1, "magnitudes tested (mildest … most severe)")
            lines += ["", *_table([*head, *controllers], body)]
    return lines


def variants_section(summary: dict) -> list[str]:
    """Per base, one row per controller x observer (x other varied axes): its faulty runs together,
    and the false alarms and recovery of its fault-free runs."""
    rows_all = summary.get("variants") or []
    extra = [a for a in summary["axes"] if a not in STANDARD and a not in FAULT_AXES]
    cols = ["controller", "observer", *extra]
    lines = ["Every fault kind, magnitude and joint together; the last two columns are the fault-free runs "
             "(kind none) of the same variant."]
    for base in dict.fromkeys(r["key"]["base"] for r in rows_all):
        body = []
        for r in (x for x in rows_all if x["key"]["base"] == base):
            ff = r.get("fault_free") or {}
            body.append([*(_value(r["key"].get(a)) for a in cols), str(r["runs"]), _pct(r["recovery"]["rate"]),
                         _interval(r["recovery"]["interval"]), _pct(r["detection"]["rate"]),
                         _pct(r["isolation"]["rate"]), _q(r["detection_delay"]),
                         _pct(ff["recovery"]["rate"]) if ff else "—",
                         _g(ff["false_alarms"]["per_hour"]) if ff else "—"])
        lines += ["", f"### {base}", "",
                  *_table([*(TITLES.get(a, a) for a in cols), "faulty runs", "recovered", "95 % interval",
                           "detected", "isolated", "delay [s]", "fault-free recovered", "fault-free false alarms /h"],
                          body)]
    return lines


def breakdown_section(summary: dict) -> list[str]:
    extra = _extra_axes(summary, TABLE_AXES)
    cols = [*extra, *TABLE_AXES]
    lines = ["Per base, summed over magnitudes and joints. Detection and isolation: over the faulty runs whose "
             "thresholds were calibrated; false alarms: per hour monitored in the calibrated runs that completed; "
             "delay over the detected runs, NRMSE over the completed faulty runs, as median (90th percentile)."]
    for base in dict.fromkeys(k["key"]["base"] for k in summary["kinds"]):
        rows = [k for k in summary["kinds"] if k["key"]["base"] == base]
        notes: dict[str, int] = {}
        body = [[*(_value(r["key"].get(a)) for a in cols), str(r["runs"]), _pct(r["recovery"]["rate"]),
                 _interval(r["recovery"]["interval"]), _pct(r["detection"]["rate"]), _pct(r["isolation"]["rate"]),
                 _g(r["false_alarms"]["per_hour"]), _q(r["detection_delay"]), _nrmse(r, notes)] for r in rows]
        lines += ["", f"### {base}", "",
                  *_table([*(TITLES.get(a, a) for a in cols), "runs", "recovered", "95 % interval", "detected",
                           "isolated", "false alarms /h", "delay [s]", "NRMSE"], body)]
        if notes:
            lines += ["", "NRMSE null: " + "; ".join(f"({k}) {why}" for why, k in notes.items()) + "."]
    return lines


def _nrmse(r: dict, notes: dict) -> str:
    """A breakdown row's NRMSE; '— (1)' where it is null in every faulty run, (1) a reason below the table."""
    cell = _q(r["estimate_nrmse"])
    why = (r.get("null") or {}).get("estimate_nrmse")
    if cell != "—" or not why:         # a row of fault-free runs has nothing to explain
        return cell
    reason = "; ".join(why)
    return f"— ({notes.setdefault(reason, len(notes) + 1)})"


def document(summary: dict, image_prefix: str = "figures/") -> str:
    """The campaign's report in Markdown, from ``summary`` (summary.summarize) alone."""
    meta = summary.get("meta", {})
    lines = [f"# Campaign {summary.get('campaign') or ''}".rstrip(), "", *headline(summary), "",
             "## By controller and observer level", "", *variants_section(summary), "",
             "## Fault-tolerance envelope", "", *envelope_section(summary), "",
             "## Breakdown", "", *breakdown_section(summary), "", "## Recovery heatmaps", ""]
    for name, sel in figure_plan(summary):
        what = ", ".join(f"{TITLES.get(a, a)} {v}" for a, v in sel.items() if v is not None)
        lines += [f"![recovery over magnitude × joint: {what}]({image_prefix}{name})", ""]
    if meta.get("command"):
        lines += [f"Regenerated by `{meta['command']}`.", ""]
    return "\n".join(lines)


def write_report(summary: dict, out_dir, image_prefix: str = "figures/") -> Path:
    """``out_dir``/report.md: ``document(summary, image_prefix)``, written atomically."""
    path = Path(out_dir) / "report.md"
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text(path, document(summary, image_prefix))
    return path


__all__ = ["document", "write_report"]
