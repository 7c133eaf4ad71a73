"""``dftc compare``: every controller, DFTC gain regime and observer level on one scenario's faults.

The variants (regimes.variant): dftc and dftc_nocomp in both gain regimes (paper, practical),
pid, computed_torque and smc (no regime, ``-``), each at the five observer levels (local,
torque_sensor, model_based, momentum, truth; studies/regimes.py observers()): 35 runs. Each variant also runs its fault-free twin, which sets its
detection thresholds (fdi.report) and gives the fault-free post/pre tracking ratio.

The runs go through ``batch.simulate_many`` a few at a time (memory stays bounded: a paper
file records every sample); of each trace only the rows and the figure's window are kept.
Output: DIR/comparison.csv (one row per variant x joint), DIR/comparison.json (the same rows,
the scenario name and the figure's curves), DIR/comparison.png (figures/comparison_plot.py: every
faulty joint, the built-in controllers and every registered user controller, figure_variants).

Windows are those of analysis/metrics.py, per joint: ``tracking_max_transient`` is max |q_d - q| over
the joint's transient window (a faulty joint: [own onset, own onset + 1 s]; a healthy one:
[first onset, last onset + 1 s]), ``post_pre_ratio`` is tracking_rmse_post / tracking_rmse_pre,
and ``post_pre_ratio_fault_free`` is the same ratio of the fault-free twin over the faulty
run's windows. A value that is not finite (a diverged run) is None, an empty CSV cell. Each
call runs the fault-free twins first (told the faulty run's onsets) and hands their thresholds
to the variants, so that every value is that of every control sample (analysis/tallies.py).
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numba
import numpy as np

from dftc.io.atomic import replacing, write_text
from dftc.engine.batch import check_threads, simulate_many
from dftc.engine.watch import Watch, twin_watch
from dftc.analysis import tallies
from dftc.analysis.fdi import calibrated, calibration_runs
from dftc.analysis.metrics import (SETTLE_FROM, joint_metrics, max_abs, own_onsets, post_mask, pre_mask, ratio,
    rms, trace_windows, transient_mask)
from dftc.studies.regimes import CONTROLLERS, check_name_room, controllers, observers, variant, variant_name
from dftc.io.scenario import REGIMES, Scenario, ScenarioError
from dftc.io.trace import Trace

NO_REGIME = "-"                 # the regime column of the baselines (the regime is DFTC's)
FIGURE_OBSERVER = "torque_sensor"
FIGURE_VARIANTS = (("dftc", "practical"), ("dftc_nocomp", "practical"), ("pid", NO_REGIME),
                   ("computed_torque", NO_REGIME), ("smc", NO_REGIME))
FIGURE_WINDOW = (-0.5, 2.0)     # s around each faulty joint's own onset
RUNS_PER_CALL = 8               # runs per simulate_many call (at least; more with more cores), as long
                                # as their recordings stay within the scenario's simulation.max_record_mb
HEAD = ("controller", "regime", "observer", "decentralized", "joint", "faulty")
TAIL = ("tracking_max_transient", "detection_delay", "isolated_joint", "false_alarms", "post_pre_ratio",
        "post_pre_ratio_fault_free", "coupling_explained", "false_estimate_ratio", "completed")


def figure_variants() -> tuple[tuple[str, str], ...]:
    """(controller, regime) of comparison.png's curves, at FIGURE_OBSERVER: FIGURE_VARIANTS and then
    every registered user controller (a DFTC-like one, named dftc..., in its practical regime)."""
    users = controllers()[len(CONTROLLERS):]
    return FIGURE_VARIANTS + tuple((c, "practical" if c.startswith("dftc") else NO_REGIME) for c in users)


def variants() -> list[tuple[str, str, str]]:
    """(controller, regime, observer) of every variant, in the order of the rows."""
    out = []
    for controller in controllers():
        regimes = REGIMES if controller.startswith("dftc") else (NO_REGIME,)
        for regime in regimes:
            for observer in observers():
                out.append((controller, regime, observer))
    return out


def decentralized(controller: str, observer: str) -> bool:
    """False where a centralized unit takes part (the model_based, momentum and truth observers, computed
    torque: the components labelled ``centre``)."""
    from dftc.components import registry
    kind = "dftc" if controller.startswith("dftc") else controller
    return registry.get("controller", kind).centre is None and registry.get("observer", observer).centre is None


def columns(metric_keys) -> list[str]:
    """The CSV columns, given the keys of one metrics.joint_metrics dict."""
    return [*HEAD, *(k for k in metric_keys if k not in ("joint", "faulty")), *TAIL]


def variant_of(sc: Scenario, controller: str, regime: str, observer: str, faults: bool = True) -> Scenario:
    """regimes.variant with this module's regime column (``-`` for the baselines)."""
    return variant(sc, controller, "paper" if regime == NO_REGIME else regime, observer, faults)


# ----------------------------------------------------------------------------- per-run quantities

def _finite(x):
    if x is None:
        return None
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    x = float(x)
    return x if math.isfinite(x) else None


def explained_share(err: np.ndarray, z: np.ndarray) -> float | None:
    """Share of ``err`` explained by ``z`` in least squares: 1 - sum((err - beta z)^2) / sum(err^2),
    beta = sum(err z) / sum(z^2) (0 if z is zero); None if err is zero or either holds a
    non-finite sample. In [0, 1]; invariant to the scale of either (computed on power-of-two
    scaled copies, so values near the float limit do not overflow)."""
    err = np.asarray(err, dtype=float)
    z = np.asarray(z, dtype=float)
    if err.size == 0 or not (np.isfinite(err).all() and np.isfinite(z).all()):
        return None
    err = np.ldexp(err, -int(np.frexp(np.max(np.abs(err)))[1]))
    if z.size:
        z = np.ldexp(z, -int(np.frexp(np.max(np.abs(z)))[1]))
    ee = float(np.dot(err, err))
    if not ee > 0.0:
        return None
    zz = float(np.dot(z, z))
    beta = float(np.dot(err, z)) / zz if zz > 0.0 else 0.0
    res = err - beta * z
    share = 1.0 - float(np.dot(res, res)) / ee
    return min(1.0, max(0.0, share)) if math.isfinite(share) else None


def transient(trace: Trace) -> list[float | None]:
    """Per joint, max |q_d - q| over its transient window (analysis/metrics.py; None without samples
    there or when not finite)."""
    out = []
    with np.errstate(over="ignore", invalid="ignore"):
        e = trace.q_d - trace.q
    for i, w in enumerate(trace_windows(trace)):
        s = None if w.transient_start is None else tallies.span(trace, i, w.transient_start, w.transient_end, True)
        out.append(s.max(tallies.E) if s is not None else max_abs(e[transient_mask(trace.t, w), i]))
    return out


def post_pre_ratios(trace: Trace, windows_of: Trace | None = None) -> list[float | None]:
    """Per joint, RMS(q_d - q) over its post window / RMS over its pre window (analysis/metrics.py), with
    the windows of ``windows_of`` if given (the fault-free twin over its faulty run's windows)."""
    with np.errstate(over="ignore", invalid="ignore"):
        e = trace.q_d - trace.q
    t = trace.t
    out = []
    for i, w in enumerate(trace_windows(trace, windows_of)):
        post, pre = tallies.span(trace, i, w.post_start), tallies.span(trace, i, w.pre_start, w.pre_end)
        if post is not None and pre is not None:
            out.append(ratio(post.rms(tallies.E), pre.rms(tallies.E)))
        else:
            out.append(ratio(rms(e[post_mask(t, w), i]), rms(e[pre_mask(t, w), i])))
    return out


def _tallied_extras(trace: Trace, onset: float) -> list[tuple] | None:
    """Per joint (coupling_explained, max|f_a_hat| after the first onset, max|f_a| there) from the
    tallies, or None where the run is measured from its samples."""
    out = []
    for i in range(trace.n_joints):
        settled, after = tallies.span(trace, i, SETTLE_FROM), tallies.span(trace, i, onset)
        if settled is None or after is None:
            return None
        out.append((settled.explained(), after.fault_estimate_max, after.max(tallies.F)))
    return out


def _run_fdi(trace: Trace, twin, settings: dict) -> list[dict]:
    """Per joint: its own detection_delay (None for a healthy joint or a missed fault) and the run's
    isolated_joint and false_alarms; all None when the twin calibrates no threshold (it diverged)."""
    from dftc.analysis import fdi
    try:
        rep = fdi.report(trace, twin, settings)
    except ValueError:
        return [{"detection_delay": None, "isolated_joint": None, "false_alarms": None}] * trace.n_joints
    return [{"detection_delay": _finite(j["detection_delay"]) if j["detection_delay"] is not None else None,
             "isolated_joint": rep["isolated_joint"], "false_alarms": rep["false_alarms"]} for j in rep["joints"]]


def rows_of_run(controller: str, regime: str, observer: str, trace: Trace, twin,
                fdi_settings: dict) -> list[dict]:
    """The rows of one variant (one per joint) from its trace and its fault-free twin's (a Trace, or
    the list of fdi.calibration_runs fault-free runs: the thresholds come from all, the fault-free
    ratio from the first)."""
    twins = list(twin) if isinstance(twin, (list, tuple)) else [twin]
    jm = joint_metrics(trace)
    free_ratio = post_pre_ratios(twins[0], windows_of=trace)
    onset = min(trace.fault_onsets)
    trans = transient(trace)
    fdi = _run_fdi(trace, twins, fdi_settings)
    settled = trace.t >= SETTLE_FROM
    after = trace.t >= onset
    peak = max_abs(trace.f_a[after])
    extras = _tallied_extras(trace, onset)
    if extras is not None:
        peak = None if any(f is None for _, _, f in extras) else max(f for _, _, f in extras)
    rows = []
    for i, m in enumerate(jm):
        j = m["joint"]
        false_est = None
        if not m["faulty"] and (extras is not None or after.any()) and peak is not None and peak > 0.0:
            false_est = ratio(extras[i][1] if extras is not None else max_abs(trace.f_a_hat[after, i]), peak)
        with np.errstate(over="ignore", invalid="ignore"):
            err = trace.f_a_hat[settled, i] - trace.f_a[settled, i]
        row = {"controller": controller, "regime": regime, "observer": observer,
               "decentralized": decentralized(controller, observer), "joint": j, "faulty": m["faulty"]}
        row.update({k: v for k, v in m.items() if k not in ("joint", "faulty")})
        row.update({
            "tracking_max_transient": trans[i],
            **fdi[i],
            "post_pre_ratio": ratio(m["tracking_rmse_post"], m["tracking_rmse_pre"]),
            "post_pre_ratio_fault_free": free_ratio[i],
            "coupling_explained": (extras[i][0] if extras is not None else
                                   explained_share(err, trace.coupling[settled, i])),
            "false_estimate_ratio": _finite(false_est),
            "completed": bool(trace.completed and all(t.completed for t in twins)),
        })
        rows.append({k: _finite(v) if not isinstance(v, str) else v for k, v in row.items()})
    return rows


def figure_window(trace: Trace, joint: int, onset: float) -> dict:
    """The figure's share of one trace: q_d - q and u of ``joint`` around ``onset``, reduced to
    comparison_plot.reduce_curve's bins."""
    from dftc.figures.comparison_plot import reduce_curve
    m = (trace.t >= onset + FIGURE_WINDOW[0]) & (trace.t <= onset + FIGURE_WINDOW[1])
    i = joint - 1
    with np.errstate(over="ignore", invalid="ignore"):
        e = trace.q_d[m, i] - trace.q[m, i]
    return reduce_curve(trace.t[m], e, trace.u[m, i], trace.completed)


# ----------------------------------------------------------------------------- the comparison

def faulty_joints(sc: Scenario) -> dict[int, float]:
    """Each faulty joint and its own earliest onset, in the order the faults act (ties: lower joint)."""
    own = own_onsets([f["joint"] for f in sc.faults], [f["onset"] for f in sc.faults])
    return dict(sorted(own.items(), key=lambda item: (item[1], item[0])))


def twins_of(sc: Scenario, v: tuple) -> list[Scenario]:
    """Variant ``v``'s fault-free runs: fdi.calibration_runs of them, each with its own noise
    (run numbers after the scenario's own)."""
    base = variant_of(sc, *v, faults=False)
    return [base.replace("run", run) for run in calibration_runs(sc.run, sc.fdi["calibration_runs"])]


def _runs_per_call(sc: Scenario, threads: int | None) -> int:
    """Variants per simulate_many call (each with its 1 + calibration_runs runs)."""
    from dftc.io.schema import record_bytes, recording
    group = 1 + sc.fdi["calibration_runs"]
    per_run = record_bytes(sc.n_joints, recording(sc.simulation)[3])
    cores = threads or numba.get_num_threads()
    want = max(RUNS_PER_CALL, cores)
    fit = max(group, int(sc.simulation["max_record_mb"] * 2 ** 20) // max(per_run, 1))
    return max(1, min(want, fit) // group)


def _run_chunk(chunk, threads, onsets, curves, log, drawn: tuple = ()) -> list[dict]:
    """Two simulate_many calls: the variants' fault-free runs (told the faulty run's onsets), then
    the variants with their thresholds; keeps the rows and the figure's windows (the traces,
    views of the recording buffers, go when this returns)."""
    twins = simulate_many([s for _, _, tw in chunk for s in tw], threads,
                          [twin_watch(v.faults) for _, v, tw in chunk for _ in tw])
    twins_of_v, at = [], 0
    for _, _, tw_sc in chunk:
        twins_of_v.append(twins[at:at + len(tw_sc)])
        at += len(tw_sc)
    watch = [Watch(thresholds=calibrated(tw, v_sc.fdi)) for (_, v_sc, _), tw in zip(chunk, twins_of_v)]
    traces = simulate_many([v for _, v, _ in chunk], threads, watch)
    rows = []
    for ((controller, regime, observer), v_sc, _), tr, tw in zip(chunk, traces, twins_of_v):
        rows += rows_of_run(controller, regime, observer, tr, tw, v_sc.fdi)
        if not tr.completed and log:
            log(f"{v_sc.name}: {tr.message}")
        if observer == FIGURE_OBSERVER and (controller, regime) in drawn:
            curves[(controller, regime)] = {j: figure_window(tr, j, o) for j, o in onsets.items()}
    return rows


def check(sc: Scenario, threads: int | None = None) -> None:
    """What compare() refuses before it runs or writes anything: a scenario without faults or whose
    name leaves no room for its variants' (ScenarioError), a thread count numba cannot use (BatchError)."""
    if not sc.faults:
        raise ScenarioError("faults: compare needs at least one fault")
    check_threads(threads)
    check_name_room(sc.name, max((variant_name(sc.name, *v, faults=False) for v in variants()), key=len))


def compare(sc: Scenario, out_dir: str | Path, threads: int | None = None, log=None) -> list[dict]:
    """Run every variant of ``sc`` and its fault-free twin; write comparison.csv, .json and .png
    into ``out_dir``; return the rows (one per variant x joint)."""
    check(sc, threads)
    out = Path(out_dir)
    plan, figure = variants(), figure_variants()
    pairs = [(v, variant_of(sc, *v), twins_of(sc, v)) for v in plan]
    per_call = _runs_per_call(sc, threads)
    from dftc.figures.plots import MAX_ROWS
    onsets = faulty_joints(sc)
    shown = dict(list(onsets.items())[:MAX_ROWS])     # the figure's rows: only their curves are kept
    rows: list[dict] = []
    curves: dict[tuple, dict] = {}
    for start in range(0, len(pairs), per_call):
        chunk = pairs[start:start + per_call]
        if log:
            log(f"{sc.name}: variants {start + 1}-{start + len(chunk)} of {len(pairs)} ...")
        rows += _run_chunk(chunk, threads, shown, curves, log, figure)
    out.mkdir(parents=True, exist_ok=True)
    write_rows(rows, out / "comparison.csv")
    drawn = [(_label(c, r), curves[(c, r)]) for c, r in figure if (c, r) in curves]
    write_text(out / "comparison.json", json.dumps({"scenario": sc.name, "rows": rows,
                                                    "figure": {"observer": FIGURE_OBSERVER,
                                                               "curves": [name for name, _ in drawn]}},
                                                   indent=2) + "\n")
    from dftc.figures.comparison_plot import plot_comparison
    with replacing(out / "comparison.png") as tmp:
        plot_comparison(drawn, sc.name, onsets, FIGURE_OBSERVER, tmp)
    return rows


def _label(controller: str, regime: str) -> str:
    return controller if regime == NO_REGIME else f"{controller} ({regime})"


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def write_rows(rows: list[dict], path: str | Path) -> None:
    """The rows as CSV, every float at full precision, None as an empty cell (written atomically)."""
    cols = list(rows[0])
    with replacing(path) as tmp, open(tmp, "w", encoding="utf-8", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow([_cell(r[c]) for c in cols])


def diverged(rows: list[dict]) -> list[tuple[str, str, str]]:
    """(controller, regime, observer) of the variants whose run did not complete."""
    seen = []
    for r in rows:
        key = (r["controller"], r["regime"], r["observer"])
        if not r["completed"] and key not in seen:
            seen.append(key)
    return seen


def _g(x, spec=".3g") -> str:
    return "-" if x is None else format(x, spec)


def summary(rows: list[dict]) -> str:
    """A short text table of the faulty joints' rows."""
    head = ("controller", "regime", "observer", "joint", "max transient [rad]", "torque TV [N m/s]",
            "detection delay [s]")
    body = [(r["controller"], r["regime"], r["observer"], str(r["joint"]), _g(r["tracking_max_transient"]),
             _g(r["torque_tv"]), _g(r["detection_delay"])) for r in rows if r["faulty"]]
    widths = [max(len(x) for x in col) for col in zip(head, *body)]
    fmt = lambda cells: "  ".join(c.ljust(w) for c, w in zip(cells, widths)).rstrip()  # noqa: E731
    return "\n".join([fmt(head), fmt(["-" * w for w in widths]), *map(fmt, body)])
