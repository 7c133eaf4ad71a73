"""The figure of what each module sensed against the truth, over a short time window (by default
around the first fault's onset: default_window).

One row per joint shown (at most plots.MAX_ROWS, the faulty joints first, as figures/plots.py chooses
them), three columns sharing the time axis [s]:

* position [rad]: the true q and the sensed q_sensed (quantised, delayed);
* velocity [rad/s]: the true dq and the sensed dq_sensed (measured, or a filtered difference);
* torque [N m]: the command u, what the healthy actuator delivers for it (u_actuator, lagging
  u), and, where a module reads a torque sensor, the true output torque tau_s and the sensed
  tau_s_sensed; where none does, the column says so.

Each subplot's title gives the largest |sensed - true| in the window. What a module reads and
commands is held over its control period, so those signals are drawn as steps when every
control sample is recorded; quantisation steps and delays are then visible at the default zoom.
Values beyond +-plots.DISPLAY_LIMIT or not finite are drawn as figures/plots.py draws them (just past
the others, NaN left out), counted in the header; a run that stopped early keeps its message
in red there.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from dftc.figures import plots
from dftc.io.atomic import replacing
from dftc.figures.plots import MAX_ONSETS, MAX_POINTS, MAX_ROWS, _display, _figure, _minmax_line, _Notes, _save
from dftc.io.trace import Trace

FILENAME = "sensing.png"
WINDOW_START = 1.0          # s: a fault-free run's default window starts here (after the start-up transient) ...
WINDOW_S = 0.2              # ... and lasts this long; shorter or stopped runs: the last WINDOW_S recorded
LEAD_S = 0.05               # s: a faulty run's window starts this long before its first fault's onset

__all__ = ["plot_sensing", "default_window", "FILENAME", "WINDOW_START", "WINDOW_S", "LEAD_S"]

_COLUMNS = (("position", "rad", "q", "q_sensed"), ("velocity", "rad/s", "dq", "dq_sensed"),
            ("torque", "N m", "tau_s", "tau_s_sensed"))
_SYMBOLS = {"q": "q", "dq": "\\dot q", "tau_s": "\\tau_s"}


def _first_onset(trace: Trace) -> float | None:
    onsets = plots._onsets_by_time(trace)
    return next(iter(onsets), None)


def default_window(trace: Trace) -> tuple[float, float]:
    """Of a completed run with a fault, WINDOW_S s from LEAD_S before its first onset (moved to lie
    within the samples); of a completed fault-free run that long, [WINDOW_START, WINDOW_START +
    WINDOW_S]; otherwise the last WINDOW_S s recorded (all of them if fewer), ending at the last
    sample."""
    t = np.asarray(trace.t, dtype=float)
    onset = _first_onset(trace)
    if trace.completed and onset is not None and t.size >= 2:
        first, last = float(t[0]), float(t[-1])
        t0 = max(first, min(onset - LEAD_S, last - WINDOW_S))
        return t0, min(last, t0 + WINDOW_S)
    end = WINDOW_START + WINDOW_S
    long_enough = math.isfinite(trace.duration) and trace.duration >= end and t.size and t[-1] >= WINDOW_START
    if trace.completed and long_enough:
        return WINDOW_START, end
    if t.size == 0:
        return 0.0, max(float(trace.duration), 0.0) or 1.0
    t1 = float(t[-1])
    t0 = max(float(t[0]), t1 - WINDOW_S)
    if t1 <= t0:
        t1 = t0 + (float(trace.record_period) if trace.record_period > 0 else 1.0)
    return t0, t1


def _window(window) -> tuple[float, float]:
    try:
        t0, t1 = (float(v) for v in window)
    except (TypeError, ValueError):
        raise ValueError(f"window: must be a pair (t0, t1) of times in s, got {window!r}") from None
    if not (math.isfinite(t0) and math.isfinite(t1) and t0 < t1):
        raise ValueError(f"window: must be finite with t0 < t1, got ({t0:g}, {t1:g})")
    return t0, t1


def _joints(trace: Trace, joints) -> tuple[list[int], int]:
    """(the joints drawn, how many were asked for): figures/plots.py's choice, or the given 1-based joints
    (each once, 1 to n) cut to MAX_ROWS."""
    n = trace.n_joints
    if joints is None:
        return plots._rows(trace), n
    chosen: list[int] = []
    for j in joints:
        if isinstance(j, bool) or not isinstance(j, (int, np.integer)) or not 1 <= j <= n:
            raise ValueError(f"joints: each must be a joint number from 1 to {n}, got {j!r}")
        if int(j) in chosen:
            raise ValueError(f"joints: joint {int(j)} is given twice")
        chosen.append(int(j))
    if not chosen:
        raise ValueError("joints: give at least one joint")
    return chosen[:MAX_ROWS], len(chosen)


class _SensingNotes(_Notes):
    """figures/plots.py's header notes plus this figure's own (how the samples are drawn)."""

    def __init__(self, trace: Trace, shown: list[int], of: int):
        super().__init__(trace, shown, of)
        self.extra: list[str] = []

    def lines(self) -> list[str]:
        return super().lines() + self.extra


def _signal(trace: Trace, name: str, j: int, sl: slice) -> np.ndarray:
    """Joint j's samples of ``name`` in the window; NaN where the trace does not hold it."""
    x = trace.signals.get(name)
    if x is None or x.ndim != 2 or x.shape[1] < j:
        return np.full(sl.stop - sl.start, np.nan)
    return np.asarray(x[sl, j - 1], dtype=float)


def _max_abs_difference(a: np.ndarray, b: np.ndarray) -> float | None:
    with np.errstate(over="ignore", invalid="ignore"):
        d = np.abs(a - b)
    d = d[~np.isnan(d)]              # inf where one side is off the float range
    return float(d.max()) if d.size else None


def _draw(ax, t, x, notes: _Notes, steps: bool, **kw) -> None:
    """One signal: every sample (as steps for a held signal) or, past MAX_POINTS samples, the
    min-max line of figures/plots.py."""
    y = _display(x, notes)
    if t.size > MAX_POINTS:
        t, y = _minmax_line(t, y, MAX_POINTS)
        steps = False
    ax.plot(t, y, drawstyle="steps-post" if steps else "default", **kw)


def _mark(ax, trace: Trace, notes: _Notes, joint: int, t0: float, t1: float) -> None:
    """This joint's fault onsets inside the window (at most MAX_ONSETS) and, for a run that
    stopped early, the part of the window it did not simulate."""
    own = [o for o, js in notes.onsets.items() if joint in js and t0 <= o <= t1]
    for k, o in enumerate(own[:MAX_ONSETS]):
        ax.axvline(o, label="fault onset" if k == 0 else None, **plots._ONSET_STYLE)
    notes.onsets_left_out = max(notes.onsets_left_out, len(own) - MAX_ONSETS)
    last = float(trace.t[-1]) if trace.t.size else 0.0
    if not trace.completed and last < t1:
        ax.axvspan(max(last, t0), t1, color="0.85", zorder=0, label="not simulated")


def _fmt(v: float | None, unit: str) -> str:
    return "no finite pair" if v is None else f"{v:.3g} {unit}"


def plot_sensing(trace: Trace, path, joints=None, window=None):
    """Draw true against sensed signals of ``trace`` over ``window`` = (t0, t1) s (default:
    default_window) for ``joints`` (1-based; default: figures/plots.py's choice of at most MAX_ROWS)
    and write the PNG to ``path`` atomically. Returns the matplotlib Figure (closed; its
    axes, lines and texts can be inspected); raises ValueError on a bad joint or window."""
    t0, t1 = default_window(trace) if window is None else _window(window)
    path = Path(path)
    what = f"true vs sensed signals, t = {t0:.4g} to {t1:.4g} s"
    if not (trace.signals and trace.n_joints > 0):
        fig, axes = _figure(1, 3)
        for ax in axes[0]:
            ax.text(0.5, 0.5, "no samples recorded", ha="center", va="center", transform=ax.transAxes)
        return _write(fig, path, trace, what, 1, None)
    shown, asked = _joints(trace, joints)
    notes = _SensingNotes(trace, shown, asked)
    notes.extra.append("\u0394: sensed - true, its largest magnitude in the window (delay and quantisation "
                       "included)")
    t_all = np.asarray(trace.t, dtype=float)
    # the sample held at t0, then every one up to t1
    i0 = max(int(np.searchsorted(t_all, t0, side="right")) - 1, 0)
    i1 = int(np.searchsorted(t_all, t1, side="right"))
    sl = slice(i0, max(i0, i1))
    t = t_all[sl]
    every = trace.record_period / trace.control_period if trace.control_period > 0 else 1.0
    steps = abs(every - 1.0) < 1e-9
    if not steps:
        notes.extra.append(f"one control sample in {every:.3g} recorded: held values drawn as lines "
                           "(simulation.record_every = 1 shows each sample)")
    if t.size > MAX_POINTS:
        notes.extra.append(f"{t.size} samples in the window: drawn through each bin's minimum and maximum "
                           "(a shorter window shows each sample)")
    fig, axes = _figure(len(shown), 3)
    whole = slice(0, t_all.size)
    for r, j in enumerate(shown):
        for c, (quantity, unit, true_name, sensed_name) in enumerate(_COLUMNS):
            ax = axes[r, c]
            true, sensed = _signal(trace, true_name, j, sl), _signal(trace, sensed_name, j, sl)
            symbol = _SYMBOLS[true_name]
            if quantity == "torque":
                _draw(ax, t, _signal(trace, "u", j, sl), notes, steps, color="C4", linewidth=1.0,
                      label="command $u$")
                _draw(ax, t, _signal(trace, "u_actuator", j, sl), notes, steps, color="C1", linewidth=1.4,
                      label="healthy actuator's torque $u_{actuator}$")
            title = f"joint {j} {quantity}: max $|\\Delta {symbol}|$ = {_fmt(_max_abs_difference(sensed, true), unit)}"
            if quantity == "torque" and not np.isfinite(_signal(trace, true_name, j, whole)).any():
                ax.text(0.02, 0.96, "no torque sensor read", ha="left", va="top", fontsize=8, color="0.3",
                        transform=ax.transAxes, bbox=dict(facecolor="white", edgecolor="0.7", alpha=0.85))
                title = f"joint {j} {quantity}"
            else:
                _draw(ax, t, true, notes, False, color="C0", linewidth=1.8, label="true")
                _draw(ax, t, sensed, notes, steps, color="C3", linewidth=1.0, label="sensed")
            if t.size == 0:
                ax.text(0.5, 0.5, "no samples in the window", ha="center", va="center", transform=ax.transAxes)
            _mark(ax, trace, notes, j, t0, t1)
            ax.set_title(title, fontsize=9)
            ax.set_ylabel(f"{quantity} [{unit}]")
            ax.set_xlim(t0, t1)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    return _write(fig, path, trace, what, len(shown), notes)


def _write(fig, path: Path, trace: Trace, what: str, rows: int, notes):
    """figures/plots.py's header and layout, saved beside ``path`` and renamed into place."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with replacing(path) as tmp:
        _save(fig, tmp, trace, what, rows, notes)
    return fig
