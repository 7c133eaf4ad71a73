"""``dftc evaluate``: compare on the paper's two faults and on faults from the library; EVALUATION.md.

Each scenario of SCENARIOS goes through compare.compare into DIR/<scenario>/. The document is
generated from the rows alone (``document``): every number in it is a row's value or computed
from rows, and the goals and the closing advice are evaluated on them, so both stay true when
the numbers change. Every faulty joint of a scenario is judged, each over its own windows
(analysis/metrics.py); a scenario with several faulty joints counts as one case per faulty joint.
"""
from __future__ import annotations

from pathlib import Path

from dftc.io import atomic
from dftc.studies.compare import NO_REGIME, compare, variants
from dftc.analysis.metrics import own_onsets
from dftc.studies.regimes import PRACTICAL
from dftc.io.scenario import PAPER, Scenario, shipped

LIBRARY = ("library_incipient_a", "library_intermittent_a", "library_loss_of_effectiveness_a")
ROTOR = ("modular_3dof",)    # an arm with rotor inertia on the motor side of each torque sensor
SCENARIOS = (*PAPER, *LIBRARY, *ROTOR)

NRMSE_GOAL = 0.05            # faulty joint's fault_estimate_nrmse at the torque_sensor level
SETTLING_GOAL = 0.2          # s, fault_settling_time
FALSE_ESTIMATE_GOAL = 0.05   # healthy joints' max |f_a_hat| after onset / the fault's peak (strictly below)
DETECTION_GOAL = 0.05        # s, detection_delay
TRANSIENT_FACTOR = 1.0 / 3.0  # dftc's tracking_max_transient <= this x dftc_nocomp's (practical regime)
SWEEP_RATIO = 0.9 * TRANSIENT_FACTOR  # the practical preset is chosen with this margin (studies/regime_sweep.py)

COMMAND = "dftc evaluate --out out/evaluation --docs docs"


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


# ----------------------------------------------------------------------------- row selection

def _f(x, spec=".3g") -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    return format(x, spec)


def _own_onsets(rows: list[dict]) -> dict[int, float]:
    """Each faulty joint's own onset (the fault_onset of its rows)."""
    faulty = [r for r in rows if r["faulty"]]
    return own_onsets([r["joint"] for r in faulty], [r["fault_onset"] for r in faulty])


def faulty_joints(rows: list[dict]) -> list[int]:
    """The faulty joints, in the order their faults act (earliest fault_onset; ties: lower joint)."""
    onset = _own_onsets(rows)
    return sorted(onset, key=lambda j: (onset[j], j))


def first_faulty_joint(rows: list[dict]) -> int | None:
    """The joint of the first fault (earliest fault_onset, lowest joint among equal onsets)."""
    js = faulty_joints(rows)
    return js[0] if js else None


def first_onset_joints(rows: list[dict]) -> list[int]:
    """The faulty joints whose fault acts first (several when onsets are equal)."""
    onset = _own_onsets(rows)
    return [j for j in faulty_joints(rows) if onset[j] == min(onset.values())]


def pick(rows: list[dict], controller: str, regime: str, observer: str, joint: int | None = None) -> list[dict]:
    """The rows of one variant (all joints, or one)."""
    return [r for r in rows if r["controller"] == controller and r["regime"] == regime and r["observer"] == observer
            and (joint is None or r["joint"] == joint)]


def _one(rows, controller, regime, observer, joint) -> dict | None:
    got = pick(rows, controller, regime, observer, joint)
    return got[0] if got else None


def _value(row: dict | None, key: str):
    return None if row is None else row.get(key)


def _label(r: dict) -> str:
    reg = "" if r["regime"] == NO_REGIME else f" {r['regime']}"
    return f"{r['controller']}{reg}, {r['observer']}"


def _paper(results) -> list[str]:
    return [n for n in PAPER if n in results]


# ----------------------------------------------------------------------------- goals

def _goal(goal, scenario, variant, criterion, measured, met) -> dict:
    return {"goal": goal, "scenario": scenario, "variant": variant, "criterion": criterion,
            "measured": measured, "met": bool(met) if measured is not None else False}


def _le(x, bound) -> bool:
    return x is not None and x <= bound


def goals(results: dict[str, list[dict]]) -> list[dict]:
    """The evaluation's goals on the paper configurations, each with its measured value and met.

    Per faulty joint where a goal names one. (1) torque_sensor, dftc in both regimes: each faulty
    joint's fault_estimate_nrmse <= NRMSE_GOAL and fault_settling_time <= SETTLING_GOAL, the healthy
    joints' largest false_estimate_ratio below FALSE_ESTIMATE_GOAL (if the arm has healthy joints).
    (2) FDI at torque_sensor, dftc in both regimes: each faulty joint's detection_delay <=
    DETECTION_GOAL, isolated_joint = the joint of the first fault (any of them among equal
    onsets), false_alarms = 0. (3) practical regime at torque_sensor: each faulty joint's
    tracking_max_transient <= TRANSIENT_FACTOR x dftc_nocomp's, and dftc practical's torque_tv
    below dftc paper's. A missing value is not met.
    """
    out = []
    for name in _paper(results):
        rows = results[name]
        joints = faulty_joints(rows)
        for regime in ("paper", "practical"):
            var = f"dftc {regime}, torque_sensor"
            for j in joints:
                fr = _one(rows, "dftc", regime, "torque_sensor", j)
                nrmse, settle = _value(fr, "fault_estimate_nrmse"), _value(fr, "fault_settling_time")
                out.append(_goal(1, name, var, f"joint {j}: fault_estimate_nrmse ≤ {NRMSE_GOAL:g}", nrmse,
                                 _le(nrmse, NRMSE_GOAL)))
                out.append(_goal(1, name, var, f"joint {j}: fault_settling_time ≤ {SETTLING_GOAL:g} s", settle,
                                 _le(settle, SETTLING_GOAL)))
            healthy = [r for r in pick(rows, "dftc", regime, "torque_sensor") if not r["faulty"]]
            ratios = [r["false_estimate_ratio"] for r in healthy]
            worst = None if any(x is None for x in ratios) else max(ratios, default=None)
            if healthy:                                 # an arm whose every joint is faulty has none
                out.append(_goal(1, name, var, "healthy joints: max false_estimate_ratio < "
                                               f"{FALSE_ESTIMATE_GOAL:g}", worst,
                                 worst is not None and worst < FALSE_ESTIMATE_GOAL))
        first = first_onset_joints(rows)
        for regime in ("paper", "practical"):
            var = f"dftc {regime}, torque_sensor"
            for j in joints:
                delay = _value(_one(rows, "dftc", regime, "torque_sensor", j), "detection_delay")
                out.append(_goal(2, name, var, (f"joint {j}: " if len(joints) > 1 else "") +
                                 f"detection_delay ≤ {DETECTION_GOAL:g} s", delay, _le(delay, DETECTION_GOAL)))
            fr = _one(rows, "dftc", regime, "torque_sensor", joints[0]) if joints else None
            iso, fa = _value(fr, "isolated_joint"), _value(fr, "false_alarms")
            want = f"= {first[0]}" if len(first) == 1 else "in {" + ", ".join(map(str, first)) + "}"
            out.append(_goal(2, name, var, f"isolated_joint {want}", iso, iso in first))
            out.append(_goal(2, name, var, "false_alarms = 0", fa, fa == 0))
        for j in joints:
            comp = _one(rows, "dftc", "practical", "torque_sensor", j)
            nocomp = _one(rows, "dftc_nocomp", "practical", "torque_sensor", j)
            paper = _one(rows, "dftc", "paper", "torque_sensor", j)
            a, b = _value(comp, "tracking_max_transient"), _value(nocomp, "tracking_max_transient")
            ratio = a / b if a is not None and b else None
            out.append(_goal(3, name, "dftc / dftc_nocomp, practical, torque_sensor",
                             f"joint {j}: tracking_max_transient ratio ≤ 1/{1 / TRANSIENT_FACTOR:g}", ratio,
                             _le(ratio, TRANSIENT_FACTOR)))
            a, b = _value(comp, "torque_tv"), _value(paper, "torque_tv")
            ratio = a / b if a is not None and b else None
            out.append(_goal(3, name, "dftc practical / dftc paper, torque_sensor",
                             f"joint {j}: torque_tv ratio < 1", ratio, ratio is not None and ratio < 1.0))
    return out


GOAL_TITLES = {1: "fault estimate with a torque sensor", 2: "detection and isolation with a torque sensor",
               3: "the practical regime"}


# ----------------------------------------------------------------------------- the document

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
        "- `oracle`, **centralized**: the fault torque from the whole arm's model and every joint's state "
        "(position, velocity, torque), a model-based reference for observers without torque sensing.",
        "",
        "Column `decentralized` is false for the oracle observer or the computed-torque controller. Each of the "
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
    "nominal model of computed torque and of the oracle is the plant itself. The torque-sensor and oracle "
    "figures are therefore upper bounds; on hardware the observer bandwidth (`observer.bandwidth`) trades "
    "sensor noise against lag, and the thresholds (`[fdi]`) must cover the sensor's noise.",
    "- **The oracle is not always ahead of the sensor.** It predicts each sample period with the trapezoidal "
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


def _faulty_rows(results) -> dict[str, tuple[str, int, list[dict]]]:
    """The cases of the advice: one per faulty joint of each scenario, named by the scenario (and
    ``joint j`` where it has several) -> (scenario, joint, that joint's rows of every variant)."""
    out = {}
    for name, rows in results.items():
        joints = faulty_joints(rows)
        for j in joints:
            out[name if len(joints) == 1 else f"{name} joint {j}"] = (name, j, [r for r in rows if r["joint"] == j])
    return out


def _best(rows, key, keep=lambda r: True) -> dict | None:
    cand = [r for r in rows if keep(r) and r["completed"] and r[key] is not None]
    return min(cand, key=lambda r: r[key]) if cand else None


def advice(results: dict[str, list[dict]]) -> list[str]:
    """The sentences of "Choosing a controller for a modular arm", each computed from the rows, over
    one case per faulty joint (per scenario where each has one faulty joint)."""
    cases = _faulty_rows(results)
    fr = {name: rows for name, (_, _, rows) in cases.items()}
    joint_of = {name: j for name, (_, j, _) in cases.items()}
    first_of = {name: first_onset_joints(results[sc]) for name, (sc, _, _) in cases.items()}
    names = list(fr)
    n = len(names)
    out = []
    if not n:
        return out
    what_n = "scenarios" if n == len(results) else "faulty joints"
    # 1. the smallest transient, decentralized and centralized
    parts, ct_better, ct_total = [], 0, 0
    for name in names:
        best = _best(fr[name], "tracking_max_transient", lambda r: r["decentralized"])
        if best is None:
            continue
        parts.append(f"{name}: {_label(best)} ({best['tracking_max_transient']:.3g} rad)")
        ct = _best(fr[name], "tracking_max_transient", lambda r: r["controller"] == "computed_torque")
        if ct is not None:
            ct_total += 1
            ct_better += ct["tracking_max_transient"] < best["tracking_max_transient"]
    if parts:
        out.append("Smallest faulty-joint transient among the decentralized variants: " + "; ".join(parts) + ".")
    beaten, tot = 0, 0
    for name in names:
        d = _best(fr[name], "tracking_max_transient", lambda r: r["controller"] == "dftc")
        b = _best(fr[name], "tracking_max_transient", lambda r: r["controller"] in ("pid", "smc", "computed_torque"))
        if d is not None and b is not None:
            tot += 1
            beaten += d["tracking_max_transient"] < b["tracking_max_transient"]
    if tot:
        out.append(f"The best dftc variant has a smaller faulty-joint transient than the best baseline (pid, smc, "
                   f"computed_torque, any observer level) on {beaten} of {tot} {what_n}.")
    if ct_total:
        out.append(f"Centralized computed torque, which needs the whole arm's model and every joint's state, has a "
                   f"smaller transient than that on {ct_better} of {ct_total} {what_n}.")
    # 2. mean rank of the decentralized variants, with and without a torque sensor
    for observer, what in (("torque_sensor", "with a joint torque sensor in each module"),
                           ("local", "without torque sensors (local observer)")):
        ranks: dict[str, list[int]] = {}
        for name in names:
            cand = [r for r in fr[name] if r["observer"] == observer and r["decentralized"] and r["completed"]
                    and r["tracking_max_transient"] is not None]
            for k, r in enumerate(sorted(cand, key=lambda r: r["tracking_max_transient"])):
                ranks.setdefault(_label(r), []).append(k + 1)
        full = {lab: sum(v) / len(v) for lab, v in ranks.items() if len(v) == n}
        if full:
            lab = min(full, key=full.get)
            out.append(f"Ranked by faulty-joint transient on each of the {n} {what_n}, the best mean rank {what} "
                       f"is {lab} (mean rank {full[lab]:.3g} of {len(full)}).")
    # the observer level under the same controller
    for regime in ("practical", "paper"):
        smaller, tot = 0, 0
        for name in names:
            j = joint_of[name]
            a = _value(_one(fr[name], "dftc", regime, "local", j), "tracking_max_transient")
            b = _value(_one(fr[name], "dftc", regime, "torque_sensor", j), "tracking_max_transient")
            if a is not None and b is not None:
                tot += 1
                smaller += a < b
        if tot:
            out.append(f"dftc {regime}'s faulty-joint transient is smaller with the local observer than with the "
                       f"torque sensor on {smaller} of {tot} {what_n}.")
    # 3. compensation
    counts: dict[str, list[int]] = {}
    for name in names:
        for r in fr[name]:
            if r["controller"] != "dftc":
                continue
            o = _one(fr[name], "dftc_nocomp", r["regime"], r["observer"], r["joint"])
            if o is None or r["tracking_max_transient"] is None or o["tracking_max_transient"] is None:
                continue
            c = counts.setdefault(r["regime"], [0, 0])
            c[0] += r["tracking_max_transient"] < o["tracking_max_transient"]
            c[1] += 1
    if counts:
        out.append("Feeding the fault estimate back (dftc against dftc_nocomp, same regime and observer level) "
                   "reduces the faulty joint's transient in " +
                   ", ".join(f"{k} of {t} pairs in the {regime} regime" for regime, (k, t) in counts.items()) + ".")
    # 4. the torque sensor and the fault estimate
    acc = {}
    for observer in ("local", "torque_sensor"):
        vals = [r["fault_estimate_nrmse"] for name in names for r in fr[name]
                if r["controller"] == "dftc" and r["observer"] == observer]
        acc[observer] = (sum(_le(v, NRMSE_GOAL) for v in vals), len(vals))
    (k_loc, n_loc), (k_ts, n_ts) = acc["local"], acc["torque_sensor"]
    if n_loc and n_ts:
        s = (f"dftc's fault estimate reaches NRMSE ≤ {NRMSE_GOAL:g} in {k_loc} of {n_loc} runs with the local "
             f"observer and in {k_ts} of {n_ts} with the torque sensor")
        if k_loc == 0 and k_ts > 0:
            s += "; in these runs an accurate fault estimate needs the joint torque sensor"
        elif k_ts > k_loc:
            s += "; the joint torque sensor makes an accurate fault estimate more frequent"
        elif k_ts == k_loc:
            s += "; the torque sensor does not change that count"
        out.append(s + ".")
    # 5. the regimes
    lower, total, factors = 0, 0, []
    for name in names:
        p = _one(fr[name], "dftc", "paper", "torque_sensor", joint_of[name])
        q = _one(fr[name], "dftc", "practical", "torque_sensor", joint_of[name])
        if p and q and p["torque_tv"] and q["torque_tv"] is not None:
            total += 1
            lower += q["torque_tv"] < p["torque_tv"]
            factors.append(p["torque_tv"] / q["torque_tv"] if q["torque_tv"] > 0 else float("inf"))
    if total:
        s = f"The practical regime gives dftc a lower faulty-joint torque variation than the paper regime on {lower} " \
            f"of {total} {what_n} (torque_sensor level"
        if factors and all(f < float("inf") for f in factors):
            s += (f"; paper / practical {min(factors):.3g}" if len(factors) == 1 else
                  f"; paper / practical between {min(factors):.3g} and {max(factors):.3g}")
        out.append(s + ").")
    # 6. detection
    for observer in ("torque_sensor", "local"):
        ok, tot = 0, 0
        for name in names:
            j = joint_of[name]
            r = _one(fr[name], "dftc", "practical", observer, j)
            if r is None:
                continue
            tot += 1
            ok += (_le(r["detection_delay"], DETECTION_GOAL) and r["isolated_joint"] in first_of[name]
                   and r["false_alarms"] == 0)
        if tot:
            out.append(f"Detection within {DETECTION_GOAL:g} s on the right joint without false alarms (dftc "
                       f"practical, {observer}): {ok} of {tot} {what_n}.")
    # 7. divergence
    bad = sorted({(name, _label(r)) for name in results for r in results[name] if not r["completed"]})
    if bad:
        out.append("Diverged: " + "; ".join(f"{name}: {lab}" for name, lab in bad) + ".")
    return out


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
