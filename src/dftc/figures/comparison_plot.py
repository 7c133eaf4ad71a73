"""The figure of ``dftc compare``: every faulty joint under every controller, around its own onset.

One row per faulty joint, in the order the faults act: left, its tracking error q_d - q [rad];
right, its control torque u [N m]; one colour per controller, all at one observer level, time
[s] on each row's own axis. A signal that chatters at the sample rate is drawn as in figures/plots.py:
a light min-max band per short time bin and a line through the bin means. Samples that are
not finite or beyond plots.DISPLAY_LIMIT in magnitude (a diverged run) are left out of the
drawing, and at most plots.MAX_ROWS faulty joints are drawn (the first to be faulted; the title
says how many there are).
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from dftc.figures.plot_bins import _bin_size, _fmt_duration  # noqa: E402
from dftc.figures.plots import DISPLAY_LIMIT, DPI, MAX_ROWS, WIDTH_IN, envelope  # noqa: F401, E402

MAX_POINTS = 1500          # bins per curve
SYMLOG_SPREAD = 20.0       # peak errors further apart than this: symmetric log scale for the error axis
ROW_IN = 2.6               # figure height per faulty joint
HEADER_IN = 0.95           # title and legend
_ONSET_STYLE = dict(color="0.25", linestyle=":", linewidth=1.3)


def reduce_curve(t, e, u, completed: bool) -> dict:
    """What the figure keeps of one controller's joint: envelope() of e and u (MAX_POINTS bins),
    the peak |e| and the bin duration; drops samples beyond DISPLAY_LIMIT."""
    t = np.asarray(t, dtype=float)
    out = {"completed": bool(completed), "bin_s": _bin_seconds(t), "per_sample": t.size <= MAX_POINTS}
    for name, x in (("e", e), ("u", u)):
        x = np.asarray(x, dtype=float)
        x = np.where(np.abs(np.nan_to_num(x, nan=np.inf)) <= DISPLAY_LIMIT, x, np.nan)
        out[name] = envelope(t, x, MAX_POINTS)
        finite = np.abs(x[np.isfinite(x)])
        out[f"{name}_peak"] = float(finite.max()) if finite.size else None
    return out


def _bin_seconds(t: np.ndarray) -> float | None:
    """The duration of one envelope bin of samples ``t`` (plot_bins' bin size), None with fewer than 2."""
    if t.size < 2:
        return None
    return float(f"{_bin_size(t.size, MAX_POINTS) * float(np.median(np.diff(t))):.9g}")


def _bin_label(s: float | None) -> str:
    return _fmt_duration(s) if s else ""


def _draw(ax, t_c, lo, hi, mean, color, label=None, band: bool = True) -> None:
    if band:            # a bin of one sample has min = max = mean: no band
        ax.fill_between(t_c, lo, hi, color=color, alpha=0.18, linewidth=0)
    ax.plot(t_c, mean, color=color, linewidth=1.2, label=label)


def _symlog(ax, peaks: list, unit: str) -> str:
    """A symmetric log scale where the controllers' peaks are more than SYMLOG_SPREAD apart (all of them
    visible); the title's note, or ''."""
    if not peaks or max(peaks) <= SYMLOG_SPREAD * min(peaks):
        return ""
    lin = 10.0 ** np.floor(np.log10(min(peaks)))
    ax.set_yscale("symlog", linthresh=lin, linscale=1.0)
    return f" (symlog, linear within \u00b1{lin:.0e} {unit})"


def plot_comparison(curves: list[tuple[str, dict]], scenario: str, onsets: dict[int, float],
                    observer: str, path) -> Path:
    """``curves``: (label, {joint: reduce_curve(...)}) per controller; ``onsets``: each faulty
    joint's own onset, in row order; the first MAX_ROWS are drawn. Writes ``path`` (PNG)."""
    path = Path(path)
    joints = list(onsets)[:MAX_ROWS]
    rows = max(1, len(joints))
    fig, axes = plt.subplots(rows, 2, figsize=(WIDTH_IN, HEADER_IN + ROW_IN * rows), dpi=DPI, squeeze=False)
    try:
        bin_label, per_sample, drawn = "", True, 0
        for r, joint in enumerate(joints):
            ax_e, ax_u = axes[r]
            peaks, u_peaks = [], []
            for k, (label, by_joint) in enumerate(curves):
                c = by_joint.get(joint)
                if c is None or c["e"][0].size == 0:
                    continue
                bin_label = bin_label or _bin_label(c["bin_s"])
                per_sample, drawn = per_sample and c.get("per_sample", False), drawn + 1   # the note: every curve's
                name = label if c["completed"] else f"{label} (diverged)"
                _draw(ax_e, *c["e"], f"C{k}", label=name if r == 0 else None, band=not c.get("per_sample"))
                _draw(ax_u, *c["u"], f"C{k}", band=not c.get("per_sample"))
                if c["e_peak"]:
                    peaks.append(c["e_peak"])
                if c.get("u_peak"):
                    u_peaks.append(c["u_peak"])
            scale, u_scale = _symlog(ax_e, peaks, "rad"), _symlog(ax_u, u_peaks, "N m")
            for ax in (ax_e, ax_u):
                ax.axvline(onsets[joint], label="fault onset" if ax is ax_e and r == 0 else None, **_ONSET_STYLE)
                ax.grid(True, alpha=0.3)
                ax.set_xlabel("time [s]")
            ax_e.set_ylabel(f"$q_{{d,{joint}}} - q_{{{joint}}}$ [rad]")
            ax_e.set_title(f"joint {joint}: tracking error{scale}", fontsize=10)
            ax_u.set_ylabel(f"$u_{{{joint}}}$ [N m]")
            ax_u.set_title(f"joint {joint}: control torque{u_scale}", fontsize=10)
        height = HEADER_IN + ROW_IN * rows
        fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - HEADER_IN / height), pad=0.5, h_pad=0.8)
        note = f"\nlines: {bin_label} bin means; shaded: min\u2013max per bin" if bin_label else ""
        if per_sample and drawn:
            note = "\nlines: every sample"
        which = f"faulty joint {joints[0]}" if len(joints) == 1 else \
            "faulty joints " + ", ".join(str(j) for j in joints)
        if len(onsets) > len(joints):
            which += f" (the first {len(joints)} of {len(onsets)})"
        fig.suptitle(f"{scenario}: {which} under each controller, observer level {observer}{note}", fontsize=11)
        handles, labels = axes[0][0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 1.0 - 0.5 / height),
                   ncol=min(max(len(labels), 1), 6), fontsize=9, frameon=False)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=DPI)
    finally:
        plt.close(fig)
    return path
