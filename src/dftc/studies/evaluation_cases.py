"""What the evaluation judges: its scenarios, the goals' bounds, the rows of a variant, and the goals.

A scenario with several faulty joints counts as one case per faulty joint, each over its own
windows (analysis/metrics.py).
"""
from __future__ import annotations

from dftc.studies.compare import NO_REGIME
from dftc.analysis.metrics import own_onsets
from dftc.io.scenario import PAPER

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


# ----------------------------------------------------------------------------- row selection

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
