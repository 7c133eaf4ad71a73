"""Reconfiguration, measured: the paper's controller parameters, unchanged, on every shipped arm.

Each shipped chain scenario (2 to 7 joints: the paper's two configurations, arms assembled
from modules, real arms from URDF) is run with a fault on a middle joint and the observer,
controller and network tables of paper_config_a. ``dftc configurations`` writes the runs and
CONFIGURATIONS.md.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from dftc.analysis import tallies
from dftc.io import atomic
from dftc.io.atomic import write_text
from dftc.studies.outputs import write_run
from dftc.io.scenario import Scenario, shipped
from dftc.engine.sim import simulate

CHAINS = ("paper_config_a", "modular_config_a", "modular_3dof", "paper_config_b", "modular_5dof",
          "modular_6dof", "ur5_arm", "panda_arm")
TRACKING_OK = 1e-3     # rad RMS, the reproduction's criterion


def _source(sc: Scenario) -> str:
    spec = sc.robot_spec
    if "modules" in spec:
        return f"{len(spec['modules'])} modules"
    if "urdf" in spec:
        return f"URDF {Path(spec['urdf']).name}"
    return f"model {spec['model']}"


def _same_parameters(sc: Scenario, paper: Scenario) -> bool:
    return sc.observer == paper.observer and sc.controller == paper.controller and sc.networks == paper.networks


def run_configurations(out: str | Path, docs_dir: str | Path | None = None, names=CHAINS) -> list[dict]:
    """Run every chain; write DIR/<name>/ (metrics, trace, figures) and DIR/CONFIGURATIONS.md."""
    out = Path(out)
    paper = shipped("paper_config_a")
    rows = []
    for name in names:
        sc = shipped(name)
        print(f"running {name} ({sc.n_joints} joints) ...", flush=True)
        tr = simulate(sc)
        m = write_run(tr, out, figures=True)
        rows.append({"scenario": sc, "metrics": m, "same_parameters": _same_parameters(sc, paper),
                     "saturation": saturation(sc, tr)})
    text = report(rows)
    write_text(out / "CONFIGURATIONS.md", text)
    if docs_dir is not None:
        d = Path(docs_dir)
        write_text(d / "CONFIGURATIONS.md", text.replace("](", "](figures/configurations/"))
        figs = d / "figures" / "configurations"
        for row in rows:
            name = row["scenario"].name
            (figs / name).mkdir(parents=True, exist_ok=True)
            for png in ("tracking.png", "fault_estimate.png"):
                atomic.copy(out / name / png, figs / name / png)
    return rows


def saturation(sc: Scenario, tr) -> list[float]:
    """Per joint, the fraction of control samples at which the module commands its torque limit."""
    out = []
    for i, j in enumerate(sc.joints):
        lim, whole = j["torque_limit"], tallies.span(tr, i)
        if whole is not None:
            out.append(whole.saturated / whole.count if np.isfinite(lim) and whole.count else 0.0)
        else:
            out.append(float(np.mean(np.abs(tr.u[:, i]) >= lim)) if np.isfinite(lim) and len(tr.t) else 0.0)
    return out


def _saturated(fractions: list[float]) -> str:
    k = int(np.argmax(fractions))
    return "none" if fractions[k] == 0.0 else f"{100 * fractions[k]:.1f} % ({k + 1})"


def _fmt(x, spec=".3g"):
    return "—" if x is None else format(x, spec)


def report(rows: list[dict]) -> str:
    lines = [
        "# Reconfiguration: one parameter set on every shipped arm", "",
        "Regenerate with `make configurations` (`dftc configurations --out out/configurations --docs docs`). "
        "Each arm runs with the observer, controller and network parameters of the paper "
        "(paper_config_a's tables, unchanged; the column `paper parameters` checks it), dt = control "
        "period = 1e-4 s, and a fault on a middle joint. Tracking windows as in docs/REPRODUCTION.md: "
        "pre = [1 s, onset), post = [onset + 1 s, end].", "",
        "| arm | joints | built from | paper parameters | fault (joint, from) | completed | worst tracking RMSE pre / post [rad] "
        "(joint) | faulty joint: tracking RMSE post [rad], fault NRMSE | max torque RMS [N m] (joint) | "
        "time at the torque limit (joint) | real-time factor |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    notes = []
    for row in rows:
        sc, m = row["scenario"], row["metrics"]
        js = m["joints"]
        f = sc.faults[0] if sc.faults else None
        fj = js[f["joint"] - 1] if f else None
        worst = max(js, key=lambda j: j["tracking_rmse_post"] if j["tracking_rmse_post"] is not None else float("inf"))
        pre = max((j["tracking_rmse_pre"] or 0.0) for j in js)
        tmax = max(js, key=lambda j: j["torque_rms"] or 0.0)
        lines.append(
            f"| {sc.name} | {sc.n_joints} | {_source(sc)} | {'yes' if row['same_parameters'] else 'NO'} | "
            f"{f['joint']}, {f['onset']:g} s | {'yes' if m['completed'] else 'no'} | "
            f"{_fmt(pre)} / {_fmt(worst['tracking_rmse_post'])} ({worst['joint']}) | "
            f"{_fmt(fj['tracking_rmse_post'])}, {_fmt(fj['fault_estimate_nrmse'])} | "
            f"{_fmt(tmax['torque_rms'])} ({tmax['joint']}) | {_saturated(row['saturation'])} | "
            f"{_fmt(m['real_time_factor'], '.1f')} |")
        ok = m["completed"] and all(j["tracking_rmse_post"] is not None and j["tracking_rmse_post"] <= TRACKING_OK
                                    and (j["tracking_rmse_pre"] or 0.0) <= TRACKING_OK for j in js)
        if not m["completed"]:
            notes.append(f"- **{sc.name}: fails.** {m['message']}.")
        elif not ok:
            bad = [j for j in js if (j["tracking_rmse_post"] or 0.0) > TRACKING_OK or (j["tracking_rmse_pre"] or 0.0) > TRACKING_OK]
            desc = "; ".join(f"joint {j['joint']}: RMSE pre {_fmt(j['tracking_rmse_pre'])}, post "
                             f"{_fmt(j['tracking_rmse_post'])} rad, torque RMS {_fmt(j['torque_rms'])} N m, coupling RMS "
                             f"{_fmt(j['coupling_rms'])} N m" for j in bad)
            notes.append(f"- **{sc.name}: tracking above {TRACKING_OK:g} rad RMS.** {desc}.")
        else:
            notes.append(f"- {sc.name}: every joint within {TRACKING_OK:g} rad RMS before and after the fault.")
    lines += ["", "## Verdict per arm", "", *notes, ""]
    good = [r for r in rows if (r["metrics"]["joints"][r["scenario"].faults[0]["joint"] - 1]["fault_estimate_nrmse"]
                                or float("inf")) <= 0.05]
    limited = [r["scenario"].name for r in rows if max(r["saturation"]) > 0.0]
    lines += [
        "## What it means", "",
        f"Tracking: {sum(1 for r in rows if r['metrics']['completed'])} of {len(rows)} arms completed; the verdicts "
        "above say which stay within the reproduction's 1e-3 rad RMS. The parameters are shared because each module "
        "scales its control law by its own nominal inertia M_i (g_i = 1/M_i in Eqs 5 and 48) and knows its own "
        "gravity and friction (Eq 2): the gains act on accelerations, not torques, so heavier joints get "
        "proportionally larger torques.",
        "",
        f"Fault estimate: the faulty joint's NRMSE is within 0.05 on {len(good)} of {len(rows)} arms. As in the "
        "reproduction, a strictly local observer reads the coupling torque of the other joints as part of its "
        "joint's fault; the more joints couple into the faulty one, the larger that share.",
        "",
        ("Torque limits: on " + ", ".join(limited) + " some joints command their torque limit (the URDFs' effort "
         "limits) for the share of samples in the column above: the hard-switching term of the paper's law "
         "(rho_2 sgn(s_v), scaled by M_i) asks for more than those actuators deliver, so the command chatters "
         "between the two limits, a relay at the sample rate, and the tracking in the table is what that relay "
         "achieves.") if limited else
        "Torque limits: no arm reaches a torque limit.",
        "",
    ]
    lines += ["## Figures", ""]
    for row in rows:
        name = row["scenario"].name
        lines.append(f"- {name}: [tracking]({name}/tracking.png), [fault estimate]({name}/fault_estimate.png)")
    return "\n".join(lines) + "\n"
