"""The figure of ``dftc compare``: the faulty joint under every controller, around the first onset.

Top: tracking error q_d - q [rad]; bottom: control torque u [N m]; one colour per controller,
all at one observer level, on one time axis [s]. A signal that chatters at the sample rate is
drawn as in plots.py: a light min-max band per short time bin and a line through the bin means.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .plots import DPI, WIDTH_IN, envelope  # noqa: E402

MAX_POINTS = 1500          # bins per curve
SYMLOG_SPREAD = 20.0       # peak errors further apart than this: symmetric log scale for the error axis
_ONSET_STYLE = dict(color="0.25", linestyle=":", linewidth=1.3)


def _bin_label(t: np.ndarray) -> str:
    if t.size < 2:
        return ""
    k = max(1, -(-t.size // MAX_POINTS))
    k += k % 2 if k > 1 else 0
    s = float(f"{k * float(np.median(np.diff(t))):.9g}")
    return f"{s * 1e3:.3g} ms" if s >= 1e-3 else f"{s * 1e6:.3g} \u00b5s"


def plot_comparison(curves: list[tuple[str, dict]], scenario: str, joint: int, onset: float,
                    observer: str, path) -> Path:
    """``curves``: (label, {"t", "e", "u", "completed"}) per controller; writes ``path`` (PNG)."""
    path = Path(path)
    fig, (ax_e, ax_u) = plt.subplots(2, 1, figsize=(WIDTH_IN, 7.0), dpi=DPI, sharex=True)
    try:
        bin_label = ""
        for k, (label, c) in enumerate(curves):
            color = f"C{k}"
            t = np.asarray(c["t"], dtype=float)
            if t.size == 0:
                continue
            bin_label = bin_label or _bin_label(t)
            name = label if c.get("completed", True) else f"{label} (diverged)"
            for ax, x in ((ax_e, c["e"]), (ax_u, c["u"])):
                t_c, lo, hi, mean = envelope(t, np.asarray(x, dtype=float), MAX_POINTS)
                ax.fill_between(t_c, lo, hi, color=color, alpha=0.18, linewidth=0)
                ax.plot(t_c, mean, color=color, linewidth=1.2, label=name if ax is ax_e else None)
        peaks = [float(np.nanmax(np.abs(c["e"]))) for _, c in curves if np.size(c["e"])]
        peaks = [p for p in peaks if np.isfinite(p) and p > 0.0]
        scale = ""
        if peaks and max(peaks) > SYMLOG_SPREAD * min(peaks):   # errors of very different sizes: all visible
            lin = 10.0 ** np.floor(np.log10(min(peaks)))
            ax_e.set_yscale("symlog", linthresh=lin, linscale=1.0)
            scale = f" (symmetric log scale, linear within \u00b1{lin:.0e} rad)"
        for ax in (ax_e, ax_u):
            ax.axvline(onset, label="fault onset" if ax is ax_e else None, **_ONSET_STYLE)
            ax.grid(True, alpha=0.3)
        ax_e.set_ylabel(f"$q_{{d,{joint}}} - q_{{{joint}}}$ [rad]")
        ax_e.set_title(f"joint {joint}: tracking error{scale}", fontsize=10)
        ax_u.set_ylabel(f"$u_{{{joint}}}$ [N m]")
        ax_u.set_title(f"joint {joint}: control torque", fontsize=10)
        ax_u.set_xlabel("time [s]")
        note = f"\nlines: {bin_label} bin means; shaded: min\u2013max per bin" if bin_label else ""
        fig.suptitle(f"{scenario}: faulty joint {joint} under each controller, observer level {observer}{note}",
                     fontsize=11)
        handles, labels = ax_e.get_legend_handles_labels()
        fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.93), ncol=min(len(labels), 6),
                   fontsize=9, frameon=False)
        fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.935), pad=0.5, h_pad=0.8)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=DPI)
    finally:
        plt.close(fig)
    return path
