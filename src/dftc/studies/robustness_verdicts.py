"""The verdict of ROBUSTNESS.md: each claim of the paper and of docs/EVALUATION.md, with what decides
it under the realistic preset, computed from robustness.json's rows and summaries."""
from __future__ import annotations

from dftc.studies.evaluation_cases import DETECTION_GOAL, NRMSE_GOAL
from dftc.studies.robustness_cases import LEVELS
from dftc.studies.robustness_format import PASS_SHARE, _compare, _g, _pct, _Study, _verdict
from dftc.studies.robustness_stats import detected_isolated

BASELINES = ("pid", "smc", "computed_torque")
DFTC = ("dftc", "dftc_nocomp")
DECENTRALIZED_LEVELS = ("local", "torque_sensor")


def _passes_detection(r: dict) -> bool:
    """The ideal evaluation's detection goal for one run: detected within DETECTION_GOAL on its joint,
    no false alarm, the run completed."""
    return detected_isolated(r) and r["detection_delay"] <= DETECTION_GOAL and r["false_alarms"] == 0


# ----------------------------------------------------------------------------- verdict

def verdicts(st: _Study) -> list[dict]:
    """The claims of the paper and of docs/EVALUATION.md, each with what decides it under the preset."""
    out = []
    sc = st.scenarios
    n = len(sc)

    # (1) the paper: the local observer estimates the fault
    meds = [st.m(s, "dftc", "local", "nrmse") for s in sc]
    k = sum(1 for x in meds if x is not None and x <= NRMSE_GOAL)
    known = [x for x in meds if x is not None]
    out.append({"source": "paper", "claim": "each module's observer (DSMO, level local) estimates its actuator fault",
                "criterion": f"median NRMSE ≤ {NRMSE_GOAL:g} (dftc, local)",
                "measured": (f"median NRMSE {_g(min(known))}–{_g(max(known))} over the {n} scenarios; "
                             f"≤ {NRMSE_GOAL:g} in {k} of {n}") if known else "every run diverged",
                "verdict": _verdict(k, n)})

    # (2) the paper: compensating the estimated fault improves tracking
    pairs = better = 0
    per_level = []
    for level in LEVELS:
        kl = nl = 0
        for s in sc:
            if (s, "dftc", level) not in st.main or (s, "dftc_nocomp", level) not in st.main:
                continue
            a, b = st.m(s, "dftc", level, "tracking_faulty"), st.m(s, "dftc_nocomp", level, "tracking_faulty")
            da, db = st.m(s, "dftc", level, "diverged"), st.m(s, "dftc_nocomp", level, "diverged")
            nl += 1
            if da is not None and db is not None and da <= db and _compare(a, b) == "lower":
                kl += 1
        pairs, better = pairs + nl, better + kl
        per_level.append(f"{level} {kl} of {nl}")
    out.append({"source": "paper", "claim": "feeding the estimated fault back (dftc against dftc_nocomp) improves "
                                            "the faulty joint's tracking",
                "criterion": "dftc's median RMS error after the onset lower, and it diverges no more often",
                "measured": f"lower in {better} of {pairs} (scenario, level) pairs: " + ", ".join(per_level),
                "verdict": _verdict(better, pairs)})

    # (3) the paper: the decentralized scheme keeps the faulty arm stable
    rows = [r for r in st.rows if r["study"] == "main" and r["controller"] == "dftc"
            and r["observer"] in DECENTRALIZED_LEVELS]
    div = sum(1 for r in rows if not r["completed"])
    out.append({"source": "paper", "claim": "the decentralized scheme keeps the faulty arm stable",
                "criterion": "no run of dftc at the decentralized levels (local, torque_sensor) diverges",
                "measured": f"{div} of {len(rows)} runs diverged",
                "verdict": "survives" if rows and div == 0 else ("not measured" if not rows else "does not survive")})

    # (4) EVALUATION: a torque sensor makes the estimate trustworthy
    p90 = [st.m(s, "dftc", "torque_sensor", "nrmse", "p90") for s in sc]
    med = [st.m(s, "dftc", "torque_sensor", "nrmse") for s in sc]
    k = sum(1 for x in p90 if x is not None and x <= NRMSE_GOAL)
    kmed = sum(1 for x in med if x is not None and x <= NRMSE_GOAL)
    known = [x for x in med if x is not None]
    out.append({"source": "EVALUATION.md", "claim": "a torque sensor makes the estimate trustworthy "
                                                    "(ideal world: NRMSE within the goal with it, never without)",
                "criterion": f"90th percentile of the NRMSE ≤ {NRMSE_GOAL:g} (dftc, torque_sensor)",
                "measured": (f"median {_g(min(known))}–{_g(max(known))}; median ≤ {NRMSE_GOAL:g} in {kmed} of {n}, "
                             f"p90 ≤ {NRMSE_GOAL:g} in {k} of {n} scenarios") if known else "every run diverged",
                "verdict": _verdict(k, n)})

    # (5) EVALUATION: the local estimate helps tracking because it cancels the coupling
    k_ts = k_nc = n_nc = 0
    for s in sc:
        loc = st.m(s, "dftc", "local", "tracking_faulty")
        if _compare(loc, st.m(s, "dftc", "torque_sensor", "tracking_faulty")) == "lower":
            k_ts += 1
        if (s, "dftc_nocomp", "local") in st.main:
            n_nc += 1
            k_nc += _compare(loc, st.m(s, "dftc_nocomp", "local", "tracking_faulty")) == "lower"
    out.append({"source": "EVALUATION.md", "claim": "the local estimate helps tracking because it cancels the "
                                                    "coupling (ideal world: dftc tracks better with it than with "
                                                    "the torque sensor on every scenario)",
                "criterion": "dftc local's median RMS error after the onset lower than dftc torque_sensor's",
                "measured": (f"lower than torque_sensor in {k_ts} of {n}; lower than without compensation "
                             f"(dftc_nocomp, local) in {k_nc} of {n_nc}"),
                "verdict": _verdict(k_ts, n)})

    # (6), (7) EVALUATION: detection within 0.05 s on the right joint without false alarms
    for level, ideal in (("torque_sensor", "on every scenario"), ("local", "on some scenarios only")):
        k = 0
        parts = []
        for s in sc:
            rs = st.runs("main", scenario=s, controller="dftc", observer=level)
            sh = sum(_passes_detection(r) for r in rs) / len(rs) if rs else 0.0
            k += sh >= PASS_SHARE
            parts.append(_pct(sh))
        out.append({"source": "EVALUATION.md",
                    "claim": f"detection within {DETECTION_GOAL:g} s on the right joint without false alarms, "
                             f"dftc {level} (ideal world: {ideal})",
                    "criterion": f"at least {_pct(PASS_SHARE)} of the runs meet it, per scenario",
                    "measured": "share of runs meeting it: " + ", ".join(parts),
                    "verdict": _verdict(k, n)})

    # (8) false alarms in fault-free operation
    fa = {r["observer"]: r for r in st.s["false_alarm"]}
    zero = [lv for lv in LEVELS if lv in fa and fa[lv]["hours"] > 0 and fa[lv]["episodes"] == 0]
    measured = "; ".join(
        f"{lv}: {_g(fa[lv]['rate_per_hour'])} per hour ({fa[lv]['episodes']} in {_g(fa[lv]['hours'])} h)"
        if fa[lv]["hours"] > 0 else f"{lv}: no run to judge ({fa[lv]['diverged']} of {fa[lv]['runs']} diverged)"
        for lv in LEVELS if lv in fa)
    judged = [lv for lv in LEVELS if lv in fa and fa[lv]["hours"] > 0]
    out.append({"source": "EVALUATION.md", "claim": "no false alarm in fault-free operation (ideal world: "
                                                    "every threshold at fdi.floor, no false alarm)",
                "criterion": "no alarm episode in the monitored fault-free hours, per observer level (dftc)",
                "measured": measured, "verdict": _verdict(len(zero), len(judged))})

    # (9) EVALUATION: the best dftc variant tracks better than the best baseline
    k = m = 0
    for s in sc:
        if not any((s, c, lv) in st.main for c in BASELINES for lv in LEVELS):
            continue
        m += 1
        k += _compare(_best(st, s, DFTC), _best(st, s, BASELINES)) == "lower"
    out.append({"source": "EVALUATION.md", "claim": "the best dftc variant tracks the faulty joint better than "
                                                    "the best baseline (ideal world: on every scenario)",
                "criterion": "smallest median RMS error after the onset among dftc variants below the baselines'",
                "measured": f"lower in {k} of {m} scenarios",
                "verdict": _verdict(k, m)})

    # (10) EVALUATION: the model-based estimate is a reference
    d = [st.m(s, "dftc", "model_based", "diverged") for s in sc]
    stable = sum(1 for x in d if x == 0.0)
    out.append({"source": "EVALUATION.md", "claim": "the model-based estimate (a centralized model) is a reference for "
                                                    "observers without torque sensing",
                "criterion": "dftc with the model-based estimate diverges in no run",
                "measured": "runs diverged: " + ", ".join(_pct(x) for x in d),
                "verdict": _verdict(stable, n)})
    return out


def _best(st: _Study, scenario: str, controllers) -> float | None:
    vals = [st.m(scenario, c, lv, "tracking_faulty") for c in controllers for lv in LEVELS]
    vals = [v for v in vals if v is not None]
    return min(vals) if vals else None

