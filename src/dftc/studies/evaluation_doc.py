"""EVALUATION.md, generated from the rows alone.

Every number in it is a row's value or computed from rows, and the goals and the closing advice
are evaluated on them, so both stay true when the numbers change.
"""
from __future__ import annotations

from dftc.studies.compare import variants
from dftc.studies.evaluation_advice import advice
from dftc.studies.evaluation_cases import (COMMAND, GOAL_TITLES, SWEEP_RATIO, TRANSIENT_FACTOR, _le, _one, _paper,
                                           _value, first_faulty_joint, goals, pick)
from dftc.studies.regimes import PRACTICAL


def _f(x, spec=".3g") -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    return format(x, spec)


def _table(head: list[str], body: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(head) + " |", "|" + "---|" * len(head), *("| " + " | ".join(r) + " |" for r in body)]


def _fault_text(f: dict) -> str:
    keys = [k for k in f if k not in ("joint", "onset", "kind")]
    params = ", ".join(f"{k} = {f[k]!r}" if isinstance(f[k], str) else f"{k} = {f[k]:g}" for k in keys)
    return f"`{f['kind']}` on joint {f['joint']} from t = {f['onset']:g} s" + (f" ({params})" if params else "")


SCENARIO_COLUMNS = ("tracking_max_transient", "tracking_rmse_post", "torque_tv", "fault_estimate_nrmse",
                    "fault_settling_time", "detection_delay", "isolated_joint", "false_alarms")
UNITS = {"tracking_max_transient": "rad", "tracking_rmse_post": "rad", "torque_tv": "N m/s",
         "fault_settling_time": "s", "detection_delay": "s"}


def _what_is_compared(info: dict) -> list[str]:
    any_info = next(iter(info.values()), None)
    bl = any_info["baselines"] if any_info else None
    pid = f" (bandwidth {bl['pid']['bandwidth']:g} rad/s)" if bl else ""
    ct = f" (bandwidth {bl['computed_torque']['bandwidth']:g} rad/s)" if bl else ""
    smc = (f" (lambda {bl['smc']['lambda']:g} 1/s, gain {bl['smc']['gain']:g}, boundary layer "
           f"{bl['smc']['boundary_layer']:g})") if bl else ""
    practical = ", ".join(f"{k} = {v:g}" for k, v in PRACTICAL.items())
    return [
        "## What is compared", "",
        "Controllers (column `controller`):", "",
        "- `dftc`, decentralized: the paper's scheme; each module's fault estimate is fed back in its dual "
        "closed-loop integral sliding-mode law (Eq 48).",
        "- `dftc_nocomp`, decentralized: the same law without the fault-compensation term.",
        f"- `pid`, decentralized: a per-joint PID on the module's nominal inertia{pid}; no fault estimate is fed back.",
        f"- `smc`, decentralized: a per-joint sliding-mode law on the nominal local model{smc}; no fault estimate "
        "is fed back.",
        f"- `computed_torque`, **centralized**: the whole arm's nominal model and every joint's state{ct}; "
        "no fault estimate is fed back.",
        "",
        "Gain regimes of the DFTC controllers (column `regime`; `-` for the other controllers):", "",
        "- `paper`: the scenario's [controller] table as written: the printed gains with hard switching.",
        f"- `practical`: a boundary layer on the switching term and moderate gains ({practical}).",
        "",
        "Observer levels (column `observer`); they set each module's fault estimate, which the FDI residual "
        "uses for every controller and only `dftc` feeds back:", "",
        "- `local`, decentralized: the paper's sliding-mode observer on the joint's own position, velocity and "
        "torque; the coupling torque of the other joints enters it like a fault.",
        "- `torque_sensor`, decentralized: a momentum observer on the module's own output-torque sensor; it "
        "needs a joint torque sensor in each module.",
        "- `model_based`, **centralized**: the fault torque from the whole arm's model and every joint's state "
        "(position, velocity, torque), a model-based reference for observers without torque sensing "
        "(docs/derivation.md D17; scenarios may still name it `oracle`, its former name, until the next release).",
        "- `momentum`, **centralized**: the generalized-momentum residual of the whole arm on the nominal model, "
        "a first-order lag of every joint's fault with no acceleration (D25).",
        "- `truth`, **centralized**: the plant's true fault torque at the sample, the upper bound of what "
        "compensation can buy (D26).",
        "",
        "Column `decentralized` is false for the model_based, momentum and truth observers or the computed-torque "
        "controller. Each of the "
        f"{len(variants())} variants also runs without its faults (the fault-free twin): it sets the "
        "detection thresholds (analysis/fdi.py) and the fault-free column `post_pre_ratio_fault_free`.",
        "",
        "Windows, per joint (dftc/analysis/metrics.py): pre = [1 s, first onset); a faulty joint's transient window is "
        "[own onset, own onset + 1 s] and its post window [own onset + 1 s, end]; a healthy joint's are "
        "[first onset, last onset + 1 s] and [last onset + 1 s, end] (with one fault both are the faulty "
        "joint's). The fault-free twin is judged over the faulty run's windows.",
        "",
        "Columns (all in DIR/<scenario>/comparison.csv, one row per variant and joint): `tracking_max_transient` "
        "max |q_d − q| over the transient window; `tracking_rmse_post` over the post window; "
        "`torque_tv` total variation of u per second; `fault_estimate_nrmse` RMS(f̂ − f) / RMS(f) over the post "
        "window; `fault_settling_time` until |f̂ − f| stays within 5 % of max|f|; `detection_delay`, "
        "`isolated_joint`, `false_alarms` from the residual |low-passed f̂| against the fault-free twin's "
        "thresholds; `post_pre_ratio` RMSE post / RMSE pre; `coupling_explained` the share of the squared "
        "estimate error f̂ − f (t ≥ 1 s) that a least-squares multiple of the coupling torque Z explains; "
        "`false_estimate_ratio` a healthy joint's max |f̂| after the first onset / the run's max |f|. — marks a value "
        "that does not exist (a metric of healthy joints only, a settling that never happens, no detection).",
        "",
    ]


def _goal_lines(results) -> list[str]:
    gs = goals(results)
    lines = ["## Goals", ""]
    if not gs:
        return lines + ["No paper configuration in this evaluation; the goals are stated on them.", ""]
    met = sum(g["met"] for g in gs)
    lines += [f"Computed from the rows of the paper configurations: {met} of {len(gs)} criteria met.", ""]
    body = [[f"({g['goal']}) {GOAL_TITLES[g['goal']]}", g["scenario"], g["variant"], g["criterion"], _f(g["measured"]),
             "met" if g["met"] else "**not met**"] for g in gs]
    return lines + _table(["goal", "scenario", "variant", "criterion", "measured", "met"], body) + [""]


def _scenario_lines(name, rows, info, image) -> list[str]:
    lines = [f"### {name}", ""]
    meta = info.get(name)
    if meta:
        if meta["description"]:
            lines += [meta["description"] + ".", ""]
        lines += ["Faults: " + "; ".join(_fault_text(f) for f in meta["faults"]) + ".", ""]
    faulty = [r for r in rows if r["faulty"]]
    several = len({r["joint"] for r in faulty}) > 1
    head = ["controller", "regime", "observer", "decentralized", *(["joint"] if several else []),
            *(f"{c} [{UNITS[c]}]" if c in UNITS else c for c in SCENARIO_COLUMNS)]
    body = []
    for r in faulty:
        mark = "" if r["completed"] else " (diverged)"
        body.append([r["controller"] + mark, r["regime"], r["observer"], _f(r["decentralized"]),
                     *([str(r["joint"])] if several else []), *(_f(r[c]) for c in SCENARIO_COLUMNS)])
    j = first_faulty_joint(rows)
    lines += [f"Faulty joint{'s' if several else ' ' + str(j)}:", ""] + _table(head, body) + [""]
    lines += [f"![{name}: faulty joint{'s' if several else ''} under each controller]({image(name)})", ""]
    return lines


def _coupling_lines(results) -> list[str]:
    lines = ["## Where the local estimate's error comes from", "",
             "A module's local observer sees only its own joint; the coupling torque Z_i of the other joints "
             "(Eq 2) acts on it like an actuator fault. Per joint, dftc_nocomp in the paper regime (the estimate is "
             "not fed back, so the local and torque_sensor levels run the very same closed loop): the local "
             "level's estimate error, the coupling's RMS, the share of the squared error that the coupling "
             "explains (`coupling_explained`), and the torque_sensor level's estimate error.", ""]
    body, shares, better, total = [], [], 0, 0
    for name in _paper(results):
        for r in pick(results[name], "dftc_nocomp", "paper", "local"):
            ts = _one(results[name], "dftc_nocomp", "paper", "torque_sensor", r["joint"])
            ts_rmse = _value(ts, "fault_estimate_rmse")
            removed = (1.0 - ts_rmse / r["fault_estimate_rmse"]
                       if ts_rmse is not None and r["fault_estimate_rmse"] else None)
            body.append([name, str(r["joint"]), _f(r["faulty"]), _f(r["fault_estimate_rmse"]), _f(r["coupling_rms"]),
                         _f(r["coupling_explained"]), _f(ts_rmse), _f(removed)])
            if r["coupling_explained"] is not None:
                shares.append(r["coupling_explained"])
            if ts_rmse is not None and r["fault_estimate_rmse"] is not None:
                total += 1
                better += ts_rmse < r["fault_estimate_rmse"]
    if not body:
        return []
    lines += _table(["scenario", "joint", "faulty", "local: fault_estimate_rmse [N m]", "coupling_rms [N m]",
                     "coupling_explained", "torque_sensor: fault_estimate_rmse [N m]",
                     "error removed by measuring the coupling"], body) + [""]
    if shares:
        s = (f"The coupling explains between {min(shares):.3g} and {max(shares):.3g} of the local estimate's "
             f"squared error (mean {sum(shares) / len(shares):.3g})")
        if total:
            s += f"; the torque sensor gives a smaller estimate error on {better} of {total} joints"
        lines += [s + ".", ""]
    lines += ["`coupling_explained` is a sample-by-sample regression: under hard switching most of Z_i is "
              "inertial coupling at the sample rate, which the observer passes through its own dynamics, so a "
              "single gain cannot explain it all and the share understates the coupling's part. The causal test "
              "is the last column: on the same trajectory, the torque-sensor level is the same module with its "
              "coupling measured (Z_i moves into the sensed torque, D16 in docs/derivation.md), and what is left "
              "is the part of the error that is not coupling. tests/test_joint_module.py shows the other side: one module alone, "
              "without coupling, estimates its fault within 5 % RMS with the local observer.", ""]
    return lines


READING = [
    "## Reading these results", "",
    "- **Control and diagnosis want different estimates.** The local observer cannot separate its joint's "
    "fault from the coupling torque, so its estimate is the sum of both. Fed back by dftc, that sum cancels the "
    "coupling as well as the fault, which is why dftc with the local observer can track better than with the "
    "torque sensor (whose estimate is the fault alone) while its fault estimate is wrong. For isolating the "
    "faulty module, or for reporting the size of a fault, the estimate must be the fault: that takes the "
    "torque sensor (or a centralized model).",
    "- **The paper regime hides the compensation.** With the printed hard-switching gains the loop rejects "
    "the fault by itself, so compensating changes little and every torque chatters at the sample rate. The "
    "practical regime is where the fault estimate has to do the work; its gains are in dftc/studies/regimes.py and "
    "justified in docs/derivation.md (D19).",
    "- **What the model leaves out.** The torque sensor is ideal: no noise, bias, quantisation or lag, and the "
    "joint is rigid between motor and sensor. Each module's friction model equals the plant's, and the "
    "nominal model of computed torque and of the model-based estimate is the plant itself. The torque-sensor and model-based "
    "figures are therefore upper bounds; on hardware the observer bandwidth (`observer.bandwidth`) trades "
    "sensor noise against lag, and the thresholds (`[fdi]`) must cover the sensor's noise.",
    "- **The model-based estimate is not always ahead of the sensor.** It predicts each sample period with the trapezoidal "
    "rule on the model (D17), which holds only while the acceleration changes slowly within a period; under "
    "hard switching it does not.",
    "- **Computed torque** has no integral action: a lasting fault leaves a steady error M(q)^-1 f / bandwidth^2 "
    "unless its fault is compensated.", ""]


def _independence_lines(results) -> list[str]:
    lines = ["## Healthy joints: independence from the fault", "",
             "dftc in the paper regime with the local observer: a healthy joint's tracking RMSE after the fault "
             "over before it (`post_pre_ratio`), next to the same ratio, over the same windows, in the fault-free "
             "twin (`post_pre_ratio_fault_free`). Equal ratios mean the fault leaves the joint's tracking as it "
             "would have been without it.", ""]
    body, changes = [], []
    for name in _paper(results):
        for r in pick(results[name], "dftc", "paper", "local"):
            if r["faulty"]:
                continue
            a, b = r["post_pre_ratio"], r["post_pre_ratio_fault_free"]
            ch = a / b - 1.0 if a is not None and b else None
            if ch is not None:
                changes.append((abs(ch), ch, name, r["joint"]))
            body.append([name, str(r["joint"]), _f(a), _f(b), "—" if ch is None else f"{100 * ch:+.3g} %"])
    if not body:
        return []
    lines += _table(["scenario", "joint", "post_pre_ratio", "post_pre_ratio_fault_free", "change"], body) + [""]
    if changes:
        _, ch, name, j = max(changes)
        lines += [f"The largest change is {100 * ch:+.3g} % ({name}, joint {j}).", ""]
    return lines


def _sweep_lines(swept: list[dict]) -> list[str]:
    if not swept:
        return []
    lines = ["## Choosing the practical regime", "",
             "dftc at the torque_sensor level (dftc/studies/regime_sweep.py): the printed gains, the chosen practical "
             "preset and presets around it. `transient ratio` is the faulty joint's tracking_max_transient with "
             "compensation over without; `healthy RMSE` the worst healthy joint's tracking_rmse_post.", ""]
    body = [[r["scenario"], r["preset"], r["gains"], _f(r["transient_ratio"]), _f(r["torque_tv"]),
             _f(r["healthy_rmse_post_max"]), _f(r["completed"])] for r in swept]
    lines += _table(["scenario", "preset", "gains", "transient ratio", "faulty torque_tv [N m/s]",
                     "healthy RMSE [rad]", "completed"], body) + [""]
    presets = list(dict.fromkeys(r["preset"] for r in swept))
    ok = [p for p in presets
          if all(_le(r["transient_ratio"], SWEEP_RATIO) and r["completed"] for r in swept if r["preset"] == p)]
    worst = {p: max((r["healthy_rmse_post_max"] for r in swept if r["preset"] == p and r["healthy_rmse_post_max"]
                     is not None), default=None) for p in ok}
    if ok and all(v is not None for v in worst.values()):
        best = min(ok, key=worst.get)
        lines += [f"Presets whose transient ratio is at most {SWEEP_RATIO:.2g} (1/{1 / TRANSIENT_FACTOR:g} with a "
                  f"10 % margin) on every configuration here: {'; '.join(ok)}. Of those, {best} keeps the worst "
                  f"healthy joint closest to its trajectory ({worst[best]:.3g} rad).", ""]
    else:
        lines += [f"No preset here keeps the transient ratio at most {SWEEP_RATIO:.2g} on every configuration.", ""]
    return lines


def document(results: dict[str, list[dict]], info: dict[str, dict] | None = None,
             image=lambda name: f"{name}/comparison.png", swept: list[dict] | None = None) -> str:
    """EVALUATION.md from the rows of each scenario (``info``: scenario_info per name, optional;
    ``swept``: regime_sweep.sweep rows, optional)."""
    info = info or {}
    names = list(results)
    lines = ["# Evaluation: controllers, gain regimes and observer levels under actuator faults", "",
             f"Regenerate with `make evaluation` (`{COMMAND}`); one scenario alone: `dftc compare <scenario> "
             "--out DIR` (DIR/comparison.csv, comparison.json, comparison.png). Every number below is computed "
             "from those rows, or, in \"Choosing the practical regime\", from the sweep's rows "
             f"(out/evaluation/regime_sweep.csv). Scenarios: {', '.join(names)}.", ""]
    lines += _what_is_compared(info)
    lines += _goal_lines(results)
    lines += ["## Scenarios", ""]
    for name in names:
        lines += _scenario_lines(name, results[name], info, image)
    lines += _coupling_lines(results)
    lines += _independence_lines(results)
    lines += _sweep_lines(swept or [])
    lines += ["## Choosing a controller for a modular arm", ""]
    lines += [f"- {s}" for s in advice(results)] + [""]
    lines += READING
    return "\n".join(lines)
