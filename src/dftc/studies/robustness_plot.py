"""The sweeps figure of ROBUSTNESS.md: where each observer level breaks down.

Two columns (the torque sensor's noise, the model's mismatch), three rows per column: the median
fault-estimate NRMSE, the share of faults detected and isolated on their joint, the share of runs
that diverged; one curve per observer level. A point whose runs all diverged has no NRMSE and is
left out of the first row (its diverged share says why).
"""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import NullLocator  # noqa: E402

from dftc.io.atomic import replacing  # noqa: F401
from dftc.figures.plots import DPI, WIDTH_IN  # noqa: F401
from dftc.studies.robustness_cases import SWEEP_BASE  # noqa: F401
from dftc.io.scenario import OBSERVER_LEVELS  # noqa: F401

SWEEPS = (("noise_sweep", "torque-sensor noise [N m RMS]"), ("mismatch_sweep", "mismatch [x the preset's spreads]"))
ROWS = (("nrmse", "median fault-estimate NRMSE"), ("detected_isolated", "detected and isolated"),
        ("diverged", "runs diverged"))
MARKERS = {"local": "o", "torque_sensor": "s", "model_based": "^"}


def _value(row: dict, key: str):
    v = row[key]
    return v["median"] if isinstance(v, dict) else v


def plot_sweeps(summary: dict, path) -> None:
    """Draw the sweeps of ``summary`` (robustness.summarize) to ``path`` (written atomically)."""
    fig, axes = plt.subplots(len(ROWS), len(SWEEPS), figsize=(WIDTH_IN, 2.4 * len(ROWS) + 1.0), dpi=DPI,
                             squeeze=False, sharex="col")
    for c, (study, xlabel) in enumerate(SWEEPS):
        rows = summary.get(study, [])
        points = sorted({r["point"] for r in rows})
        positive = [p for p in points if p > 0]
        for level in OBSERVER_LEVELS:
            mine = {r["point"]: r for r in rows if r["observer"] == level}
            for k, (key, ylabel) in enumerate(ROWS):
                ax = axes[k, c]
                xs = [p for p in points if p in mine and _value(mine[p], key) is not None]
                ys = [_value(mine[p], key) for p in xs]
                ax.plot(xs, ys, marker=MARKERS.get(level, "o"), label=level)
                ax.set_ylabel(ylabel, fontsize=9)
        if study == "noise_sweep" and positive:
            for ax in axes[:, c]:
                ax.set_xscale("symlog", linthresh=min(positive), linscale=0.5)
                ax.xaxis.set_minor_locator(NullLocator())
            axes[-1, c].set_xticks(points, [f"{p:.3g}" for p in points])
        axes[0, c].set_yscale("log")
        for ax in axes[1:, c]:
            ax.set_ylim(-0.05, 1.05)
        axes[-1, c].set_xlabel(xlabel)
        axes[0, c].set_title("torque-sensor noise" if study == "noise_sweep" else "model mismatch", fontsize=11)
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    if not handles:
        handles, labels = axes[1, 0].get_legend_handles_labels()
    height = fig.get_figheight()
    fig.suptitle(f"dftc on {SWEEP_BASE}, realistic preset: where each observer level breaks down", fontsize=12,
                 y=1.0 - 0.08 / height, va="top")
    fig.legend(handles, labels, loc="upper center", ncol=len(OBSERVER_LEVELS), frameon=False, fontsize=9,
               bbox_to_anchor=(0.5, 1.0 - 0.42 / height))
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.62 / height))
    try:
        with replacing(path) as tmp:
            fig.savefig(tmp, dpi=DPI)
    finally:
        plt.close(fig)
