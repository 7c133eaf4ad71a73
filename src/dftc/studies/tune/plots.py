"""A tune's figures: the optimisation history, the trade-off (Pareto front), the parameter
importances, and the chosen gains on the evaluation set against the held-out set."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from dftc.io.atomic import replacing
from dftc.studies.tune.objective import TERMS


def _save(fig, path: Path) -> None:
    import matplotlib.pyplot as plt
    path.parent.mkdir(parents=True, exist_ok=True)
    with replacing(path) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)


def _figure(w=6.4, h=3.6):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt.subplots(figsize=(w, h))


def history(results: list[dict], path: Path) -> None:
    """Objective of every trial (feasible: dots, infeasible: crosses) and the best so far."""
    fig, ax = _figure()
    n = np.array([r["number"] for r in results])
    j = np.array([r["objective"] for r in results])
    ok = np.array([r["feasible"] for r in results], dtype=bool)
    ax.plot(n[ok], j[ok], "o", ms=3, color="tab:blue", label="feasible")
    if (~ok).any():
        ax.plot(n[~ok], j[~ok], "x", ms=4, color="tab:red", label="infeasible (never best)")
    best, line = np.inf, []
    for r in results:
        if r["feasible"]:
            best = min(best, r["objective"])
        line.append(best)
    ax.step(n, line, where="post", color="k", lw=1.2, label="best feasible so far")
    if (j > 0).all():
        from matplotlib.ticker import FormatStrFormatter
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(FormatStrFormatter("%g"))
        ax.yaxis.set_minor_formatter(FormatStrFormatter(""))
    ax.set_xlabel("trial")
    ax.set_ylabel("objective (weighted sum of the terms)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    _save(fig, path)


def trade_off(results: list[dict], front: list[dict], axes: tuple, path: Path) -> None:
    """Two terms of every feasible trial, the front's trials marked."""
    fig, ax = _figure(5.2, 4.2)
    ok = [r for r in results if r["feasible"]]
    a, b = axes
    ax.plot([r["terms"][a] for r in ok], [r["terms"][b] for r in ok], "o", ms=3, color="0.6", label="feasible trials")
    f = sorted(front, key=lambda r: r["terms"][a])
    ax.plot([r["terms"][a] for r in f], [r["terms"][b] for r in f], "o-", ms=5, color="tab:blue",
            label="not dominated")
    ax.set_xlabel(a)
    ax.set_ylabel(b)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    _save(fig, path)


def importances(values: dict, path: Path) -> None:
    fig, ax = _figure(5.6, 0.4 * max(len(values), 3) + 1.0)
    names = list(values)[::-1]
    ax.barh(names, [values[k] for k in names], color="tab:blue")
    ax.set_xlabel("importance for the objective (PED-ANOVA, feasible trials)")
    ax.grid(alpha=0.3, axis="x")
    _save(fig, path)


def held_out(rows: list[tuple[str, dict, dict]], path: Path) -> None:
    """Per chosen set of gains (label, evaluation result, held-out result): the weighted terms side by side."""
    terms = [k for k in TERMS if k != "effort"]
    fig, axs = _figure(8.0, 3.8)
    width = 0.8 / max(2 * len(rows), 1)
    x = np.arange(len(terms))
    k = 0
    for label, train, held in rows:
        for name, res, hatch in (("evaluation", train, ""), ("held-out", held, "//")):
            if res is None:
                continue
            axs.bar(x + (k - len(rows)) * width + width / 2, [res["terms"][t] for t in terms], width,
                    label=f"{label}, {name}", hatch=hatch, alpha=0.85)
            k += 1
    axs.set_xticks(x, terms, rotation=20, fontsize=8)
    axs.set_yscale("symlog", linthresh=0.01)     # terms of good gains sit near 0, of bad ones at the cap
    axs.set_ylim(0.0, 12.0)
    axs.set_ylabel("term (0 is best, 10 the cap; linear below 0.01)")
    axs.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    axs.grid(alpha=0.3, axis="y")
    _save(fig, path)
