"""What a run figure shows of a trace and how it is laid out (see figures/plots.py).

The joints drawn (at most ``MAX_ROWS``, the faulty ones first), values beyond
+-``DISPLAY_LIMIT`` drawn just past the others, at most ``MAX_ONSETS`` fault-onset
lines per plot, the header notes that say what a figure bends or leaves out
(:class:`_Notes`), and the figure helpers: :func:`_figure` makes the grid of axes,
:func:`_save` lays out the header (title, notes, message, legend) and writes the PNG.
"""
from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from dftc.figures.plot_bins import MAX_POINTS, _minmax_line, envelope  # noqa: E402
from dftc.io.trace import Trace  # noqa: E402,F401

MAX_ROWS = 8                # joints (subplot rows) per figure
MAX_ONSETS = 10             # fault-onset lines per plot
DISPLAY_LIMIT = 1e6         # |value| drawn at most (rad, N m); beyond any arm's physics, within matplotlib's
MAX_MESSAGE_LINES = 6       # lines of a stopped run's message in the header
DPI = 110
WIDTH_IN = 10.0
ROW_IN = 2.6                # figure height per subplot row

_BAND_ALPHA = 0.3
_ONSET_STYLE = dict(color="0.25", linestyle=":", linewidth=1.3)


# ---------------------------------------------------------------------------
# what a figure shows of the trace

class _Notes:
    """What a figure bends or leaves out, for its header: values drawn at the display limit,
    onset lines left out, joints not shown."""

    def __init__(self, trace: Trace, shown: list[int], of: int, kind: str = "joints"):
        self.clipped = 0
        self.onsets_left_out = 0
        self.shown, self.of, self.kind = shown, of, kind
        self.onsets = _onsets_by_time(trace)
        self.faulty = {j for js in self.onsets.values() for j in js}

    def lines(self) -> list[str]:
        out = []
        if len(self.shown) < self.of:
            out.append(f"{self.kind} shown: {_ranges(self.shown)} of {self.of} "
                       f"({'the faulty ones first, ' if self.kind == 'joints' else ''}at most {MAX_ROWS} "
                       "per figure); every joint is in trace.npz")
        if self.onsets_left_out:
            out.append(f"at most {MAX_ONSETS} fault onsets marked per plot ({len(self.onsets)} in all)")
        if self.clipped:
            out.append(f"{self.clipped} value{'s' if self.clipped > 1 else ''} beyond \u00b1{DISPLAY_LIMIT:g} or not finite: drawn just past "
                       "the edge of the others, NaN left out; trace.npz holds them as computed")
        return out


def _display(x, notes: _Notes) -> np.ndarray:
    """x as drawn: a value beyond +-DISPLAY_LIMIT (inf included) sits just past the edge of
    the others, on its side (a tenth of their range out; at +-DISPLAY_LIMIT if none is within
    it), so that the rest keeps its scale; NaN stays NaN (a gap). Counted in ``notes``."""
    x = np.asarray(x, dtype=float)
    ok = np.abs(x) <= DISPLAY_LIMIT
    if ok.all():
        return x
    notes.clipped += int(x.size - ok.sum())
    lo, hi = -DISPLAY_LIMIT, DISPLAY_LIMIT
    if ok.any():
        lo, hi = float(x[ok].min()), float(x[ok].max())
        pad = 0.1 * (hi - lo) if hi > lo else 0.1 * max(abs(hi), 1.0)
        lo, hi = lo - pad, hi + pad
    y = np.where(ok, x, np.nan)
    y[~ok & (x > 0)] = hi
    y[~ok & (x < 0)] = lo
    return y


def _ranges(joints: list[int]) -> str:
    """[1, 2, 3, 7, 8] -> '1-3, 7, 8' (a run of three or more as a range)."""
    parts, k = [], 0
    while k < len(joints):
        e = k
        while e + 1 < len(joints) and joints[e + 1] == joints[e] + 1:
            e += 1
        parts += [f"{joints[k]}-{joints[e]}"] if e - k >= 2 else [str(j) for j in joints[k:e + 1]]
        k = e + 1
    return ", ".join(parts)


def _onsets_by_joint(trace: Trace) -> dict[int, list[float]]:
    """{1-based joint: sorted onsets} for the faults on existing joints (finite onsets)."""
    out: dict[int, list[float]] = {}
    n = trace.n_joints if trace.signals else 0
    for j, o in zip(trace.fault_joints, trace.fault_onsets):
        j, o = int(j), float(o)
        if 1 <= j <= n and np.isfinite(o):
            out.setdefault(j, []).append(o)
    return {j: sorted(v) for j, v in sorted(out.items())}


def _onsets_by_time(trace: Trace) -> dict[float, list[int]]:
    """{onset: sorted joints faulted then}, in time order."""
    out: dict[float, set[int]] = {}
    for j, ons in _onsets_by_joint(trace).items():
        for o in ons:
            out.setdefault(o, set()).add(j)
    return {o: sorted(out[o]) for o in sorted(out)}


def _faulty_in_order(by_joint: dict[int, list[float]]) -> list[int]:
    """The faulty joints, earliest onset first (ties: lower joint)."""
    return sorted(by_joint, key=lambda j: (by_joint[j][0], j))


def _rows(trace: Trace) -> list[int]:
    """The joints a per-joint figure shows, in joint order: at most MAX_ROWS, the faulty ones
    first (earliest onset first), then the others in order."""
    n = trace.n_joints
    chosen = _faulty_in_order(_onsets_by_joint(trace))[:MAX_ROWS]
    taken = set(chosen)
    for j in range(1, n + 1):
        if len(chosen) >= MAX_ROWS:
            break
        if j not in taken:
            chosen.append(j)
    return sorted(chosen)


def _t_end(trace: Trace) -> float:
    t = trace.t
    last = float(t[-1]) if t.size else 0.0
    d = float(trace.duration)
    return max(d, last) if np.isfinite(d) else last


# ---------------------------------------------------------------------------
# drawing helpers

def _band(ax, t, x, name: str, color: str, bin_label: str, notes: _Notes,
          max_points: int = MAX_POINTS) -> None:
    """Min-max band plus bin-mean line of a chattering signal; a line through every sample where
    each bin is one sample (``bin_label`` None)."""
    t_c, lo, hi, mean = envelope(t, _display(x, notes), max_points)
    if bin_label is None:
        ax.plot(t_c, mean, color=color, linewidth=1.1, label=f"{name} (every sample)")
        return
    ax.fill_between(t_c, lo, hi, color=color, alpha=_BAND_ALPHA, linewidth=0,
                    label=f"{name} (min\u2013max per {bin_label})")
    ax.plot(t_c, mean, color=color, linewidth=1.1, label=f"{name}, {bin_label} mean")


def _line(ax, t, x, notes: _Notes, max_points: int = MAX_POINTS, **kw) -> None:
    tt, xx = _minmax_line(t, _display(x, notes), max_points)
    ax.plot(tt, xx, **kw)


def _mark_onsets(ax, trace: Trace, notes: _Notes, joint: int, only_joint: bool) -> None:
    """Dotted vertical lines at fault onsets: those of ``joint`` (with ``only_joint``, only
    those), then the others, at most MAX_ONSETS, earliest first in each group; lines of
    several faulted joints carry a joint tag. A grey span where a run that stopped early has
    no samples; x range [0, duration]."""
    own = [o for o, js in notes.onsets.items() if joint in js]
    rest = [] if only_joint else [o for o, js in notes.onsets.items() if joint not in js]
    drawn = (own + rest)[:MAX_ONSETS]
    notes.onsets_left_out = max(notes.onsets_left_out, len(own) + len(rest) - len(drawn))
    tag = not only_joint and len(notes.faulty) > 1
    for k, o in enumerate(sorted(drawn)):
        ax.axvline(o, label="fault onset" if k == 0 else None, **_ONSET_STYLE)
        if tag:
            js = notes.onsets[o]
            text = f" joint{'s' if len(js) > 1 else ''} {_ranges(js[:6])}{'...' if len(js) > 6 else ''}"
            ax.text(o, 0.98, text, transform=ax.get_xaxis_transform(), fontsize=7,
                    va="top", ha="left", color="0.25", clip_on=True, in_layout=False)
    t = trace.t
    t_end = _t_end(trace)
    if not trace.completed:
        t_last = float(t[-1]) if t.size else 0.0
        if t_last < t_end:
            ax.axvspan(t_last, t_end, color="0.85", zorder=0, label="not simulated")
    if t.size == 0:
        ax.text(0.5, 0.5, "no samples recorded", ha="center", va="center", transform=ax.transAxes)
    if t_end > 0:
        ax.set_xlim(0.0, t_end)


def _figure(rows: int, cols: int):
    """Figure with a rows x cols grid of axes sharing the time axis; its header (title,
    message, legend) is laid out by :func:`_save`."""
    fig, axes = plt.subplots(rows, cols, figsize=(WIDTH_IN, ROW_IN * rows), dpi=DPI,
                             squeeze=False, sharex=True)
    return fig, axes


def _save(fig, path, trace: Trace, what: str, rows: int, notes: _Notes | None = None) -> Path:
    """Lay out the header and save: suptitle with the scenario name, the notes on what the
    figure bends or leaves out (grey), for a run that did not complete its message in red,
    and one figure legend of every distinct entry of the axes; then tight layout below the
    header, save at DPI and close the figure."""
    path = Path(path)
    try:
        entries: dict[str, object] = {}
        for ax in fig.axes:
            ax.grid(True, alpha=0.3)
            for h, lab in zip(*ax.get_legend_handles_labels()):
                entries.setdefault(lab, h)
        # signals first, then the markers (onsets, unsimulated span)
        labels = sorted(entries, key=lambda lab: lab in ("fault onset", "not simulated"))
        handles = [entries[lab] for lab in labels]
        note_lines = [w for line in (notes.lines() if notes else []) for w in textwrap.wrap(line, width=125)]
        msg_lines: list[str] = []
        if not trace.completed:
            msg_lines = textwrap.wrap(f"NOT COMPLETED: {trace.message or 'the run stopped early'}",
                                      width=115, max_lines=MAX_MESSAGE_LINES, placeholder=" ...")
        ncol = (len(labels) if len(labels) <= 5 else -(-len(labels) // 2)) or 1
        legend_rows = -(-len(labels) // ncol)
        title_in, note_in, msg_in = 0.38, 0.17 * len(note_lines), 0.19 * len(msg_lines)
        leg_in = 0.22 * legend_rows
        header_in = title_in + note_in + msg_in + leg_in + (0.08 if labels else 0.0)
        height = ROW_IN * rows + header_in
        fig.set_size_inches(WIDTH_IN, height)
        name = trace.scenario if len(trace.scenario) <= 80 else trace.scenario[:77] + "..."
        header = [fig.suptitle(f"{name}: {what}", fontsize=12, y=1.0 - 0.08 / height, va="top")]
        y_in = title_in
        for lines, size, color, extent in ((note_lines, 8, "0.3", note_in), (msg_lines, 9, "red", msg_in)):
            if lines:
                header.append(fig.text(0.5, 1.0 - (y_in - 0.02) / height, "\n".join(lines),
                                       color=color, ha="center", va="top", fontsize=size))
                y_in += extent
        if labels:
            header.append(fig.legend(handles, labels, loc="upper center", ncol=ncol, fontsize=9,
                       bbox_to_anchor=(0.5, 1.0 - (y_in - 0.06) / height), frameon=False,
                       handlelength=2.5, columnspacing=1.8, borderaxespad=0.0))
        top = 1.0 - header_in / height
        fig.tight_layout(rect=(0.0, 0.0, 1.0, top), pad=0.4, h_pad=0.8)
        # tight_layout leaves a gap below the header: measure it and lay out once more
        # (again by tight_layout, since taller axes can get other, wider tick labels)
        r = fig.canvas.get_renderer()
        header_px = min(a.get_window_extent(r).y0 for a in header)
        top_row = fig.axes[:len(fig.axes) // rows]          # subplots come row by row
        axes_px = max(ax.get_tightbbox(r).y1 for ax in top_row)
        shift = (header_px - axes_px - 0.1 * fig.dpi) / (height * fig.dpi)
        rect = (0.0, 0.0, 1.0, min(1.0, top + shift) if shift > 0 else top)
        if shift > 0:
            fig.tight_layout(rect=rect, pad=0.4, h_pad=0.8)
        _inside(fig, rect)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=DPI)
    finally:
        plt.close(fig)
    return path


def _inside(fig, rect, passes: int = 3) -> None:
    """Lay out again while an axes' labels stick out of the figure or into its neighbour's: a taller
    axes can get other, wider tick labels ('-2000' for '0'), which push its y label outwards."""
    r = fig.canvas.get_renderer()
    for _ in range(passes):
        boxes = [ax.get_tightbbox(r) for ax in fig.axes]
        out = min(b.x0 for b in boxes) < 0.0 or max(b.x1 for b in boxes) > fig.bbox.width
        # an axes' labels over the plot area of another (a column to its left)
        over = any(b.x0 < a.get_window_extent(r).x1 and a.get_window_extent(r).x0 < b.x0
                   and b.y0 < a.get_window_extent(r).y1 and a.get_window_extent(r).y0 < b.y1
                   for a in fig.axes for ax, b in zip(fig.axes, boxes) if ax is not a)
        if not (out or over):
            return
        fig.tight_layout(rect=rect, pad=0.4, h_pad=0.8)


def _no_joints(trace: Trace, path, what: str) -> Path:
    fig, axes = _figure(1, 1)
    axes[0, 0].text(0.5, 0.5, "no samples recorded", ha="center", va="center",
                    transform=axes[0, 0].transAxes)
    return _save(fig, path, trace, what, 1)


def _has_joints(trace: Trace) -> bool:
    return bool(trace.signals) and trace.n_joints > 0
