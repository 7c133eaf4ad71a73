"""report.md: each of the paper's claims, the measured numbers, and a verdict."""
from __future__ import annotations

from pathlib import Path

TRACKING_BOUND = 1e-3         # rad, the tracking requirement of a reproduction
PRECISE_NRMSE = 0.05          # what "estimated precisely" is taken to mean
PRECISE_SETTLING = 0.2        # s
INDEPENDENCE_BAND = 0.25      # healthy joints' post-onset tracking may change by less than this


def _f(x, fmt="{:.3g}"):
    return "n/a" if x is None else fmt.format(x)


def _faulty(m):
    return [j for j in m["joints"] if j["faulty"]]


def _healthy(m):
    return [j for j in m["joints"] if not j["faulty"]]


def _verdict(ok: bool) -> str:
    return "**holds**" if ok else "**does not hold**"


def write_report(res, path: str | Path, image_prefix: str = "") -> str:
    """Render the reproduction report to ``path`` and return the text."""
    names = list(res.metrics)
    L = ["# Reproduction of Zhao, Li, Liu, Li (PLoS ONE 2015)", "",
         "Regenerate with `make reproduce` (or `dftc reproduce --out out`); docs/REPRODUCTION.md is the same "
         "report written by `dftc reproduce --out out --docs docs`. Every number below comes from the "
         "`metrics.json` of the run named in its row. Windows: pre = [1 s, onset), post = [onset + 1 s, end].", ""]
    L += ["## Runs", "", "| scenario | dt [s] | control period [s] | duration [s] | completed | wall time [s] | steps/s |",
          "|---|---|---|---|---|---|---|"]
    for n in names:
        m = res.metrics[n]
        L.append(f"| {n} | {m['dt']:g} | {m['control_period']:g} | {m['duration']:g} | {m['completed']} | "
                 f"{m['wall_time_s']:.2f} | {_f(m['steps_per_second'], '{:.3g}')} |")
    L.append("")

    # claim 1
    c1 = all(j["fault_estimate_nrmse"] is not None and j["fault_estimate_nrmse"] <= PRECISE_NRMSE
             and j["fault_settling_time"] is not None and j["fault_settling_time"] <= PRECISE_SETTLING
             for n in names for j in _faulty(res.metrics[n]))
    L += ["## Claim 1: the fault is estimated \"precisely in real time\"", "",
          f"Taken to mean: NRMSE of the estimate over the post window ≤ {PRECISE_NRMSE} and the error settles "
          f"within 5 % of the fault's peak in ≤ {PRECISE_SETTLING} s.", "",
          "| scenario | joint | fault RMSE [N m] | NRMSE | settling [s] |", "|---|---|---|---|---|"]
    for n in names:
        for j in _faulty(res.metrics[n]):
            L.append(f"| {n} | {j['joint']} | {j['fault_estimate_rmse']:.3g} | {_f(j['fault_estimate_nrmse'])} | "
                     f"{_f(j['fault_settling_time'])} |")
    L += ["", f"Verdict: {_verdict(c1)} with the paper's local observer and gains.", ""]
    for n in names:
        L.append(f"![{n} fault estimate]({image_prefix}{n}/fault_estimate.png)")
    L.append("")

    # coupling
    L += ["### Why: the observer cannot tell its own fault from the coupling torque", "",
          "A joint's observer sees only q_i, dq_i and u_i. The coupling torque Z_i of Eq (2) enters its joint "
          "exactly like an actuator fault, so the injection of Eq (25) carries both. The healthy joints of the "
          "same run show it: their 'fault' estimate is pure coupling. Under the printed hard-switching gains "
          "(rho_2 = 200 with sgn) each joint's torque chatters at the sample rate, and the inertial coupling of "
          "that chattering dominates Z_i.", "",
          "| scenario | joint | faulty | coupling RMS [N m] | fault-estimate error RMS [N m] | torque RMS [N m] | torque TV [N m/s] |",
          "|---|---|---|---|---|---|---|"]
    for n in names:
        for j in res.metrics[n]["joints"]:
            L.append(f"| {n} | {j['joint']} | {j['faulty']} | {j['coupling_rms']:.3g} | {j['fault_estimate_rmse']:.3g} | "
                     f"{j['torque_rms']:.3g} | {j['torque_tv']:.3g} |")
    L += ["", "How much of the error is coupling is measured in docs/EVALUATION.md (`make evaluation`): the same "
          "modules with a joint torque sensor, where Z_i moves into the sensed torque, estimate the fault on the "
          "same trajectory, and the error that is left is the part that is not coupling.", ""]

    # claim 2
    c2 = all(j["tracking_rmse_pre"] <= TRACKING_BOUND and j["tracking_rmse_post"] <= TRACKING_BOUND
             for n in names for j in res.metrics[n]["joints"])
    L += ["## Claim 2: tracking is recovered after the fault", "",
          f"Criterion: every joint's tracking RMSE ≤ {TRACKING_BOUND:g} rad before and after the fault.", "",
          "| scenario | joint | faulty | RMSE pre [rad] | RMSE post [rad] | max post [rad] |", "|---|---|---|---|---|---|"]
    for n in names:
        for j in res.metrics[n]["joints"]:
            L.append(f"| {n} | {j['joint']} | {j['faulty']} | {j['tracking_rmse_pre']:.3g} | "
                     f"{j['tracking_rmse_post']:.3g} | {j['tracking_max_post']:.3g} |")
    L += ["", f"Verdict: {_verdict(c2)}.", ""]
    for n in names:
        L.append(f"![{n} tracking]({image_prefix}{n}/tracking.png)")
    L.append("")

    # claim 3
    rows, c3 = [], True
    for n in names:
        ff = {j["joint"]: j for j in res.fault_free[n]["joints"]}
        for j in _healthy(res.metrics[n]):
            ratio_f = j["tracking_rmse_post"] / j["tracking_rmse_pre"]
            ratio_0 = ff[j["joint"]]["tracking_rmse_post"] / ff[j["joint"]]["tracking_rmse_pre"]
            vs_free = j["tracking_rmse_post"] / ff[j["joint"]]["tracking_rmse_post"]
            c3 &= abs(vs_free - 1.0) < INDEPENDENCE_BAND
            rows.append(f"| {n} | {j['joint']} | {ratio_f:.3g} | {ratio_0:.3g} | {vs_free:.3g} |")
    L += ["## Claim 3: the faulty joint's degradation does not reach the healthy joints", "",
          f"Criterion: each healthy joint's post-window tracking RMSE in the faulty run is within "
          f"{INDEPENDENCE_BAND:.0%} of the same joint's in the fault-free run (`<name>_nofault`).", "",
          "| scenario | healthy joint | RMSE post/pre, with fault | RMSE post/pre, fault-free | RMSE post, faulty / fault-free |",
          "|---|---|---|---|---|", *rows, "", f"Verdict: {_verdict(c3)}.", ""]

    # claim 4
    same = all(res.scenarios[n].observer == res.scenarios[names[0]].observer
               and res.scenarios[n].controller == res.scenarios[names[0]].controller
               and res.scenarios[n].networks == res.scenarios[names[0]].networks for n in names)
    L += ["## Claim 4: one parameter set serves both configurations", "",
          f"The [observer], [controller] and [networks] tables of the shipped scenarios are identical: {same}. "
          f"Combined with claim 2: {_verdict(same and c2)}.", ""]

    # step check
    if res.step:
        L += ["## The results do not hinge on the step", "",
              "Each configuration rerun with the plant step halved and quartered (controller sample period "
              "unchanged). The table names the metric that changed most when halving. For scale, the run is "
              "also repeated at its own step with every initial angle moved by ±1e-9 rad: under the printed "
              "hard-switching gains the closed loop is sensitive to its initial state (its chattering pattern "
              "is not repeatable), and that spread bounds how repeatable a metric can be.", "",
              "| scenario | worst metric at dt/2 | joint | at dt | at dt/2 | change at dt/2 | < 5 % | change at dt/4 "
              "| spread of that metric, q0 ± 1e-9 | largest spread of any metric |",
              "|---|---|---|---|---|---|---|---|---|---|"]
        for n, s in res.step.items():
            w, q4, ls = s["worst"], s["quartered_same_metric"], s["largest_spread"]
            L.append(f"| {n} | {w['metric']} | {w['joint']} | {w['base']:.4g} | {w['other']:.4g} | "
                     f"{w['relative_change']:.2%} | {s['passed']} | {q4['relative_change']:.2%} | "
                     f"{s['spread_of_worst']:.2%} | {ls['relative_change']:.2%} ({ls['metric']}, joint {ls['joint']}) |")
        L.append("")
    L += ["## Torques and errors", ""]
    for n in names:
        L.append(f"![{n} errors and torques]({image_prefix}{n}/errors_torque.png)")
    L += ["", "Deviations from the printed equations, and the reconstructed plant models: docs/derivation.md, "
          "docs/models.md.", ""]
    text = "\n".join(L)
    Path(path).write_text(text, encoding="utf-8")
    return text
