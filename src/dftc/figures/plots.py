"""Figures of one run, drawn from its Trace alone.

Three figures, in the layout of the paper's Figs 2-5:

* ``fault_estimate.png``: per faulty joint, actual fault f_a against its estimate f_a_hat;
* ``tracking.png``: per joint, desired q_d against actual q;
* ``errors_torque.png``: per joint, tracking error q_d - q and control torque u.

Traces are long (typically 200,000 samples) and the torque and fault estimate
chatter at the sample rate, so a plain line through every sample is slow to draw
and renders as a solid band. Chattering signals are therefore drawn from
:func:`envelope`: a shaded band between the minimum and maximum of each short
time bin (the chattering amplitude) and a line through the bin means (the
low-frequency content). The legend names the bin duration. Smooth signals
(q, q_d, f_a) are drawn through each bin's minimum and maximum sample in time
order, which looks the same as the full-resolution line at screen resolution.

Units: time in s, joint angles and tracking errors in rad, torques and faults in N m.

Whatever the trace holds, drawing it costs a bounded time and raises nothing: a figure has at
most ``MAX_ROWS`` joint rows (the faulty joints first, then the others in order; the header
names the joints shown), a plot at most ``MAX_ONSETS`` onset lines, and a value beyond
+-``DISPLAY_LIMIT`` (a diverged run's last samples can hold 1e308 or inf) is drawn just past
the other values of its signal, NaN left out, and the header says how many there are.
trace.npz keeps every joint and every value as computed.
"""
from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from dftc.io.trace import Trace  # noqa: F401

MAX_POINTS = 4000           # bins per envelope / per decimated line
MAX_ROWS = 8                # joints (subplot rows) per figure
MAX_ONSETS = 10             # fault-onset lines per plot
DISPLAY_LIMIT = 1e6         # |value| drawn at most (rad, N m); beyond any arm's physics, within matplotlib's
MAX_MESSAGE_LINES = 6       # lines of a stopped run's message in the header
DPI = 110
WIDTH_IN = 10.0
ROW_IN = 2.6                # figure height per subplot row
FILENAMES = ("fault_estimate.png", "tracking.png", "errors_torque.png")

_BAND_ALPHA = 0.3
_ONSET_STYLE = dict(color="0.25", linestyle=":", linewidth=1.3)

__all__ = ["envelope", "plot_fault_estimates", "plot_tracking", "plot_errors_and_torques",
           "plot_run", "FILENAMES", "MAX_POINTS", "MAX_ROWS", "MAX_ONSETS", "DISPLAY_LIMIT"]


# ---------------------------------------------------------------------------
# data reduction

def _bin_size(n: int, max_points: int) -> int:
    """Samples per bin so that n samples give at most max_points bins: ceil(n / max_points),
    rounded up to an even number when above 1 so that a sign alternation from one
    sample to the next cancels in every full bin's mean."""
    if max_points < 1:
        raise ValueError(f"max_points must be >= 1, got {max_points}")
    k = max(1, -(-n // max_points))
    return k + (k % 2) if k > 1 else k


def envelope(t, x, max_points: int = MAX_POINTS):
    """Reduce a long signal to per-bin (time, min, max, mean).

    The samples are split into contiguous bins of ``k`` samples each (the last one
    may be shorter), with ``k = ceil(N / max_points)`` rounded up to an even number
    when above 1, so there are at most ``max_points`` bins and a signal that
    alternates sign from sample to sample averages out within each full bin.
    Per bin this returns the mean time ``t_c`` and the minimum ``lo``, maximum
    ``hi`` and mean ``mean`` of ``x``.

    It is used to draw a signal that chatters at the sample rate (torque, fault
    estimate) as a shaded ``lo``-``hi`` band, which shows the chattering
    amplitude, plus a line through ``mean``, which shows the low-frequency
    content that a line through every sample would hide.

    ``x`` has shape (N,) or (N, m); the reduction runs along axis 0 and the
    results have shape (n_bins,) or (n_bins, m). Non-finite samples are ignored;
    a bin with none finite gives NaN. With N <= max_points every sample is its
    own bin and lo = hi = mean = x.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.ndim != 1 or x.shape[:1] != t.shape:
        raise ValueError(f"t must be (N,) and x (N,) or (N, m); got {t.shape} and {x.shape}")
    n = t.size
    k = _bin_size(n, max_points)
    if n == 0:
        empty = np.empty((0,) + x.shape[1:])
        return np.empty(0), empty, empty.copy(), empty.copy()
    starts = np.arange(0, n, k)
    counts = np.diff(np.append(starts, n))
    t_c = np.add.reduceat(t, starts) / counts
    finite = np.isfinite(x)
    if finite.all():
        lo = np.minimum.reduceat(x, starts, axis=0)
        hi = np.maximum.reduceat(x, starts, axis=0)
        with np.errstate(over="ignore", invalid="ignore"):   # a bin mean past the float range: inf
            mean = np.add.reduceat(x, starts, axis=0) / counts.reshape((-1,) + (1,) * (x.ndim - 1))
        return t_c, lo, hi, mean
    xf = np.where(finite, x, np.nan)
    lo = np.fmin.reduceat(xf, starts, axis=0)
    hi = np.fmax.reduceat(xf, starts, axis=0)
    cnt = np.add.reduceat(finite.astype(float), starts, axis=0)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        tot = np.add.reduceat(np.where(finite, x, 0.0), starts, axis=0)
        mean = np.where(cnt > 0, tot / cnt, np.nan)
    return t_c, lo, hi, mean


def _minmax_line(t, x, max_points: int = MAX_POINTS):
    """Points of a line that looks like the full-resolution one: per bin, the samples
    at its minimum and maximum, in time order (at most 2 * max_points points)."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    x = np.where(np.isfinite(x), x, np.nan)
    n = t.size
    k = _bin_size(n, max_points)
    if k == 1:
        return t, x
    nb = n // k
    xb = x[:nb * k].reshape(nb, k)
    lo_src = np.where(np.isnan(xb), np.inf, xb)     # argmin/argmax that skip NaN;
    hi_src = np.where(np.isnan(xb), -np.inf, xb)    # an all-NaN bin picks NaN samples
    a = np.argmin(lo_src, axis=1)
    b = np.argmax(hi_src, axis=1)
    sel = (np.sort(np.stack([a, b], axis=1), axis=1) + (np.arange(nb) * k)[:, None]).ravel()
    if nb * k < n:   # the short last bin
        xt = x[nb * k:]
        ta = nb * k + int(np.argmin(np.where(np.isnan(xt), np.inf, xt)))
        tb = nb * k + int(np.argmax(np.where(np.isnan(xt), -np.inf, xt)))
        sel = np.concatenate([sel, np.sort([ta, tb])])
    return t[sel], x[sel]


def _sample_period(trace: Trace) -> float:
    t = np.asarray(trace.t, dtype=float)
    if t.size >= 2:
        d = float(np.median(np.diff(t)))
        if d > 0:
            return d
    return float(trace.record_period)


def _fmt_duration(s: float) -> str:
    if s >= 1.0:
        return f"{s:.3g} s"
    if s >= 1e-3:
        return f"{s * 1e3:.3g} ms"
    return f"{s * 1e6:.3g} \u00b5s"


def _bin_label(trace: Trace, max_points: int = MAX_POINTS) -> str:
    """Duration of one envelope bin of this trace, e.g. '5 ms'."""
    return _fmt_duration(_bin_size(trace.t.size, max_points) * _sample_period(trace))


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
    """Min-max band plus bin-mean line of a chattering signal."""
    t_c, lo, hi, mean = envelope(t, _display(x, notes), max_points)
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
        if shift > 0:
            fig.tight_layout(rect=(0.0, 0.0, 1.0, min(1.0, top + shift)), pad=0.4, h_pad=0.8)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=DPI)
    finally:
        plt.close(fig)
    return path


def _no_joints(trace: Trace, path, what: str) -> Path:
    fig, axes = _figure(1, 1)
    axes[0, 0].text(0.5, 0.5, "no samples recorded", ha="center", va="center",
                    transform=axes[0, 0].transAxes)
    return _save(fig, path, trace, what, 1)


def _has_joints(trace: Trace) -> bool:
    return bool(trace.signals) and trace.n_joints > 0


# ---------------------------------------------------------------------------
# figures

def plot_fault_estimates(trace: Trace, path) -> Path:
    """Actual fault f_a (solid) and its estimate f_a_hat (min-max band and bin mean), one
    subplot per faulty joint, with the fault onsets dotted (the paper's Figs 2 and 4).
    For a run without a fault on any joint, the (false) estimate of every joint."""
    if not _has_joints(trace):
        return _no_joints(trace, path, "actuator fault estimates")
    by_joint = _onsets_by_joint(trace)
    if by_joint:
        faulty = _faulty_in_order(by_joint)
        joints, of, kind = sorted(faulty[:MAX_ROWS]), len(faulty), "faulty joints"
        what = "actual vs estimated actuator fault"
    else:
        joints, of, kind = _rows(trace), trace.n_joints, "joints"
        what = "false fault estimates (no fault injected; the ideal estimate is 0)"
    notes = _Notes(trace, joints, of, kind)
    fig, axes = _figure(len(joints), 1)
    t = trace.t
    bl = _bin_label(trace)
    for r, j in enumerate(joints):
        ax = axes[r, 0]
        t_c, lo, hi, mean = envelope(t, _display(trace.f_a_hat[:, j - 1], notes))
        ax.fill_between(t_c, lo, hi, color="C1", alpha=_BAND_ALPHA, linewidth=0,
                        label=f"estimate (min\u2013max per {bl})")
        _line(ax, t, trace.f_a[:, j - 1], notes, color="C0", linewidth=2.6, label="actual fault")
        ax.plot(t_c, mean, color="#e8590c", linewidth=1.0, label=f"estimate, {bl} mean")
        _mark_onsets(ax, trace, notes, j, only_joint=True)
        if by_joint:
            ax.set_title(f"joint {j}: actual vs estimated actuator fault", fontsize=10)
        else:
            ax.set_title(f"joint {j}: false fault estimate (no fault injected)", fontsize=10)
        ax.set_ylabel(f"$f_{{a,{j}}}$ [N m]")
    axes[-1, 0].set_xlabel("time [s]")
    return _save(fig, path, trace, what, len(joints), notes)


def plot_tracking(trace: Trace, path) -> Path:
    """Desired q_d (dashed) and actual q (solid) of every joint shown, fault onsets dotted
    (the paper's Figs 3 and 5)."""
    what = "desired vs actual joint positions"
    if not _has_joints(trace):
        return _no_joints(trace, path, what)
    joints = _rows(trace)
    notes = _Notes(trace, joints, trace.n_joints)
    fig, axes = _figure(len(joints), 1)
    t = trace.t
    for r, j in enumerate(joints):
        ax = axes[r, 0]
        _line(ax, t, trace.q[:, j - 1], notes, color="C0", linewidth=1.8, label="actual $q$")
        _line(ax, t, trace.q_d[:, j - 1], notes, color="C3", linestyle="--", linewidth=1.2,
              label="desired $q_d$")
        _mark_onsets(ax, trace, notes, j, only_joint=False)
        ax.set_title(f"joint {j}: desired vs actual position", fontsize=10)
        ax.set_ylabel(f"$q_{{{j}}}$ [rad]")
    axes[-1, 0].set_xlabel("time [s]")
    return _save(fig, path, trace, what, len(joints), notes)


def plot_errors_and_torques(trace: Trace, path) -> Path:
    """Two columns, one row per joint shown: tracking error q_d - q [rad] and control torque
    u [N m], both as min-max band and bin mean, fault onsets dotted."""
    what = "tracking errors and control torques"
    if not _has_joints(trace):
        return _no_joints(trace, path, what)
    joints = _rows(trace)
    notes = _Notes(trace, joints, trace.n_joints)
    fig, axes = _figure(len(joints), 2)
    t = trace.t
    bl = _bin_label(trace)
    for r, j in enumerate(joints):
        ax = axes[r, 0]
        with np.errstate(over="ignore", invalid="ignore"):
            err = trace.q_d[:, j - 1] - trace.q[:, j - 1]
        _band(ax, t, err, "error", "C2", bl, notes)
        _mark_onsets(ax, trace, notes, j, only_joint=False)
        ax.set_title(f"joint {j}: tracking error $q_d - q$", fontsize=10)
        ax.set_ylabel(f"$e_{{{j}}}$ [rad]")
        ax = axes[r, 1]
        _band(ax, t, trace.u[:, j - 1], "torque", "C4", bl, notes)
        _mark_onsets(ax, trace, notes, j, only_joint=False)
        ax.set_title(f"joint {j}: control torque $u$", fontsize=10)
        ax.set_ylabel(f"$u_{{{j}}}$ [N m]")
    axes[-1, 0].set_xlabel("time [s]")
    axes[-1, 1].set_xlabel("time [s]")
    return _save(fig, path, trace, what, len(joints), notes)


def plot_run(trace: Trace, out_dir) -> list[Path]:
    """Write fault_estimate.png, tracking.png and errors_torque.png into out_dir (created
    if missing) and return their paths in that order."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [plot_fault_estimates(trace, out / FILENAMES[0]),
            plot_tracking(trace, out / FILENAMES[1]),
            plot_errors_and_torques(trace, out / FILENAMES[2])]
