"""The advice of EVALUATION.md ("Choosing a controller for a modular arm"), computed from the rows."""
from __future__ import annotations

from dftc.studies.evaluation_cases import (DETECTION_GOAL, NRMSE_GOAL, _label, _le, _one, _value,
                                           faulty_joints, first_onset_joints)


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

