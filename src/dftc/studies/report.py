"""report.md: each of the paper's claims, the measured numbers, and a verdict.

Every verdict, and every heading or sentence that states one, is computed from the numbers in
the table under it; a run that did not complete, or a value that does not exist, fails the claim
it belongs to.
"""
from __future__ import annotations

from pathlib import Path

from dftc.io.atomic import write_text
from dftc.analysis.metrics import ratio

TRACKING_BOUND = 1e-3         # rad, the tracking requirement of a reproduction
PRECISE_NRMSE = 0.05          # what "estimated precisely" is taken to mean
PRECISE_SETTLING = 0.2        # s
INDEPENDENCE_BAND = 0.25      # healthy joints' post-onset tracking may change by less than this
STEP_TOLERANCE = 0.05         # halving the step changes every metric by less than this share

WINDOWS_TEXT = ("Windows (dftc/analysis/metrics.py): pre = [1 s, first onset); post = [own onset + 1 s, end] for a "
                "faulty joint and [last onset + 1 s, end] for a healthy one (with one fault: [onset + 1 s, end]).")


def _f(x, fmt="{:.3g}"):
    return "n/a" if x is None else fmt.format(x)


def _faulty(m):
    return [j for j in m["joints"] if j["faulty"]]


def _healthy(m):
    return [j for j in m["joints"] if not j["faulty"]]


def _verdict(ok: bool) -> str:
    return "**holds**" if ok else "**does not hold**"


def _le(x, bound) -> bool:
    return x is not None and x <= bound


def _span(values) -> str:
    vals = [v for v in values if v is not None]
    if not vals:
        return "n/a"
    lo, hi = min(vals), max(vals)
    return f"{lo:.3g}" if f"{lo:.3g}" == f"{hi:.3g}" else f"{lo:.3g} to {hi:.3g}"


def _setting(res, names, what: str) -> str:
    """The observer level or gain regime of the runs, from their scenarios."""
    key = {"observer level": ("observer", "level"), "regime": ("controller", "regime")}[what]
    vals = sorted({str(getattr(res.scenarios[n], key[0]).get(key[1])) for n in names})
    return f"{what} {', '.join(vals)}"


def _claim1(res, names) -> tuple[list[str], bool]:
    ok = all(res.metrics[n]["completed"] and all(
        _le(j["fault_estimate_nrmse"], PRECISE_NRMSE) and _le(j["fault_settling_time"], PRECISE_SETTLING)
        for j in _faulty(res.metrics[n])) for n in names)
    L = ["## Claim 1: the fault is estimated \"precisely in real time\"", "",
         f"Taken to mean: NRMSE of the estimate over the post window ≤ {PRECISE_NRMSE} and the error settles "
         f"within 5 % of the fault's peak in ≤ {PRECISE_SETTLING} s.", "",
         "| scenario | joint | fault RMSE [N m] | NRMSE | settling [s] |", "|---|---|---|---|---|"]
    for n in names:
        for j in _faulty(res.metrics[n]):
            L.append(f"| {n} | {j['joint']} | {_f(j['fault_estimate_rmse'])} | {_f(j['fault_estimate_nrmse'])} | "
                     f"{_f(j['fault_settling_time'])} |")
    L += ["", f"Verdict: {_verdict(ok)} with {_setting(res, names, 'observer level')} and "
              f"{_setting(res, names, 'regime')}.", ""]
    return L, ok


def _coupling(res, names, claim1: bool) -> list[str]:
    faulty = [j["fault_estimate_rmse"] for n in names for j in _faulty(res.metrics[n])]
    healthy = [j["fault_estimate_rmse"] for n in names for j in _healthy(res.metrics[n])]
    title = ("### Why: the observer cannot tell its own fault from the coupling torque" if not claim1 else
             "### The coupling torque each observer sees")
    L = [title, "",
         "A joint's observer sees only q_i, dq_i and u_i. The coupling torque Z_i of Eq (2) enters its joint "
         "exactly like an actuator fault, so the injection of Eq (25) carries both."]
    if healthy:
        L[-1] += (f" The healthy joints of the same runs show its size: their estimate of a fault they do not "
                  f"have has an RMS of {_span(healthy)} N m over the post window, against {_span(faulty)} N m of "
                  f"the faulty joints' estimate error.")
    L += ["", "| scenario | joint | faulty | coupling RMS [N m] | fault-estimate error RMS [N m] | torque RMS [N m] "
              "| torque TV [N m/s] |", "|---|---|---|---|---|---|---|"]
    for n in names:
        for j in res.metrics[n]["joints"]:
            L.append(f"| {n} | {j['joint']} | {j['faulty']} | {_f(j['coupling_rms'])} | "
                     f"{_f(j['fault_estimate_rmse'])} | {_f(j['torque_rms'])} | {_f(j['torque_tv'])} |")
    L += ["", "How much of the error is coupling is measured in docs/EVALUATION.md (`make evaluation`): the same "
              "modules with a joint torque sensor, where Z_i moves into the sensed torque, estimate the fault on "
              "the same trajectory, and the error that is left is the part that is not coupling.", ""]
    return L


def _claim2(res, names) -> tuple[list[str], bool]:
    ok = all(res.metrics[n]["completed"] and all(
        _le(j["tracking_rmse_pre"], TRACKING_BOUND) and _le(j["tracking_rmse_post"], TRACKING_BOUND)
        for j in res.metrics[n]["joints"]) for n in names)
    L = ["## Claim 2: tracking is recovered after the fault", "",
         f"Criterion: every joint's tracking RMSE ≤ {TRACKING_BOUND:g} rad before and after the fault.", "",
         "| scenario | joint | faulty | RMSE pre [rad] | RMSE post [rad] | max post [rad] |", "|---|---|---|---|---|---|"]
    for n in names:
        for j in res.metrics[n]["joints"]:
            L.append(f"| {n} | {j['joint']} | {j['faulty']} | {_f(j['tracking_rmse_pre'])} | "
                     f"{_f(j['tracking_rmse_post'])} | {_f(j['tracking_max_post'])} |")
    L += ["", f"Verdict: {_verdict(ok)}.", ""]
    return L, ok


def _claim3(res, names) -> list[str]:
    rows, ok, mismatched = [], True, []
    for n in names:
        m, free = res.metrics[n], res.fault_free[n]
        same_windows = m.get("windows") is not None and free.get("windows") == m.get("windows")
        if not same_windows:
            mismatched.append(n)
        ok &= bool(m["completed"] and free["completed"] and same_windows)
        ff = {j["joint"]: j for j in free["joints"]}
        for j in _healthy(m):
            f0 = ff[j["joint"]] if same_windows else {"tracking_rmse_pre": None, "tracking_rmse_post": None}
            ratio_f = ratio(j["tracking_rmse_post"], j["tracking_rmse_pre"])
            ratio_0 = ratio(f0["tracking_rmse_post"], f0["tracking_rmse_pre"])
            vs_free = ratio(j["tracking_rmse_post"], f0["tracking_rmse_post"])
            ok &= vs_free is not None and abs(vs_free - 1.0) < INDEPENDENCE_BAND
            rows.append(f"| {n} | {j['joint']} | {_f(ratio_f)} | {_f(ratio_0)} | {_f(vs_free)} |")
    L = ["## Claim 3: the faulty joint's degradation does not reach the healthy joints", "",
         f"Criterion: each healthy joint's post-window tracking RMSE in the faulty run is within "
         f"{INDEPENDENCE_BAND:.0%} of the same joint's in the fault-free run (`<name>_nofault`), both over the "
         "faulty run's windows (the fault-free columns: `dftc.analysis.metrics.run_metrics(twin, windows_of=faulty)` "
         "on the two trace.npz files).", "",
         "| scenario | healthy joint | RMSE post/pre, with fault | RMSE post/pre, fault-free | RMSE post, faulty / fault-free |",
         "|---|---|---|---|---|", *rows, ""]
    if mismatched:
        L += [f"The fault-free metrics of {', '.join(mismatched)} are not over the faulty run's windows, so they "
              "are not compared.", ""]
    return L + [f"Verdict: {_verdict(ok)}.", ""]


def _step(res) -> list[str]:
    tol = f"{STEP_TOLERANCE:.0%}"
    L = ["## Dependence on the integration step", "",
         "Each configuration rerun with the plant step halved and quartered (controller sample period "
         "unchanged). The table names the metric that changed most when halving. For scale, the run is "
         "also repeated at its own step with every initial angle moved by ±1e-9 rad: under the printed "
         "hard-switching gains the closed loop is sensitive to its initial state (its chattering pattern "
         "is not repeatable), and that spread bounds how repeatable a metric can be.", "",
         f"| scenario | worst metric at dt/2 | joint | at dt | at dt/2 | change at dt/2 | < {tol} | change at dt/4 "
         "| spread of that metric, q0 ± 1e-9 | largest spread of any metric |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    held, failed = [], []
    for n, s in res.step.items():
        w, q4, ls = s["worst"], s["quartered_same_metric"], s["largest_spread"]
        passed = w["relative_change"] < STEP_TOLERANCE
        (held if passed else failed).append((n, w, q4))
        L.append(f"| {n} | {w['metric']} | {w['joint']} | {w['base']:.4g} | {w['other']:.4g} | "
                 f"{w['relative_change']:.2%} | {passed} | {q4['relative_change']:.2%} | "
                 f"{s['spread_of_worst']:.2%} | {ls['relative_change']:.2%} ({ls['metric']}, joint {ls['joint']}) |")
    L.append("")
    if not failed:
        L += [f"Verdict: the results do not hinge on the step: halving it changes every metric by less than {tol} "
              f"on {', '.join(n for n, _, _ in held)}.", ""]
    else:
        parts = [f"{n}, where halving it changes {w['metric']} of joint {w['joint']} by {w['relative_change']:.2%} "
                 f"(quartering it: {q4['relative_change']:.2%})" for n, w, q4 in failed]
        L += [f"Verdict: the results depend on the step on {'; '.join(parts)}"
              + (f"; halving it changes every metric by less than {tol} on {', '.join(n for n, _, _ in held)}"
                 if held else "") + ".", ""]
    return L


def write_report(res, path: str | Path, image_prefix: str = "") -> str:
    """Render the reproduction report to ``path`` and return the text."""
    names = list(res.metrics)
    L = ["# Reproduction of Zhao, Li, Liu, Li (PLoS ONE 2015)", "",
         "Regenerate with `make reproduce` (or `dftc reproduce --out out`); docs/REPRODUCTION.md is the same "
         "report written by `dftc reproduce --out out --docs docs`. Every number below comes from the "
         "`metrics.json` of the run named in its row, except where a table says otherwise. " + WINDOWS_TEXT, ""]
    L += ["## Runs", "", "| scenario | dt [s] | control period [s] | duration [s] | completed | wall time [s] | steps/s |",
          "|---|---|---|---|---|---|---|"]
    for n in names:
        m = res.metrics[n]
        L.append(f"| {n} | {m['dt']:g} | {m['control_period']:g} | {m['duration']:g} | {m['completed']} | "
                 f"{m['wall_time_s']:.2f} | {_f(m['steps_per_second'], '{:.3g}')} |")
    L.append("")

    lines, c1 = _claim1(res, names)
    L += lines
    for n in names:
        L.append(f"![{n} fault estimate]({image_prefix}{n}/fault_estimate.png)")
    L.append("")
    L += _coupling(res, names, c1)

    lines, c2 = _claim2(res, names)
    L += lines
    for n in names:
        L.append(f"![{n} tracking]({image_prefix}{n}/tracking.png)")
    L.append("")
    L += _claim3(res, names)

    same = all(res.scenarios[n].observer == res.scenarios[names[0]].observer
               and res.scenarios[n].controller == res.scenarios[names[0]].controller
               and res.scenarios[n].networks == res.scenarios[names[0]].networks for n in names)
    L += ["## Claim 4: one parameter set serves both configurations", "",
          f"The [observer], [controller] and [networks] tables of the shipped scenarios are identical: {same}. "
          f"Combined with claim 2: {_verdict(same and c2)}.", ""]

    if res.step:
        L += _step(res)
    L += ["## Torques and errors", ""]
    for n in names:
        L.append(f"![{n} errors and torques]({image_prefix}{n}/errors_torque.png)")
    L += ["", "Deviations from the printed equations, and the reconstructed plant models: docs/derivation.md, "
          "docs/models.md.", ""]
    text = "\n".join(L)
    write_text(Path(path), text)
    return text
