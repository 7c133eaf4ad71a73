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
low-frequency content). The legend names the bin duration; a trace of at most
``MAX_POINTS`` samples has bins of one sample, so it is drawn as a line through every
sample, without a band. Smooth signals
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

from pathlib import Path

import numpy as np

from dftc.figures.plot_bins import (  # noqa: F401  (the reduction, importable from here)
    MAX_POINTS, _bin_label, _bin_size, _fmt_duration, _minmax_line, _per_sample, _sample_period, envelope,
)
from dftc.figures.plot_layout import (  # noqa: F401  (the layout, importable from here)
    _BAND_ALPHA, _ONSET_STYLE, DISPLAY_LIMIT, DPI, MAX_MESSAGE_LINES, MAX_ONSETS, MAX_ROWS, ROW_IN, WIDTH_IN,
    _band, _display, _faulty_in_order, _figure, _has_joints, _line, _mark_onsets, _no_joints, _Notes,
    _onsets_by_joint, _onsets_by_time, _ranges, _rows, _save, _t_end,
)
from dftc.io.trace import Trace  # noqa: F401

FILENAMES = ("fault_estimate.png", "tracking.png", "errors_torque.png")

__all__ = ["envelope", "plot_fault_estimates", "plot_tracking", "plot_errors_and_torques",
           "plot_run", "FILENAMES", "MAX_POINTS", "MAX_ROWS", "MAX_ONSETS", "DISPLAY_LIMIT"]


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
    bl = None if _per_sample(trace) else _bin_label(trace)
    for r, j in enumerate(joints):
        ax = axes[r, 0]
        t_c, lo, hi, mean = envelope(t, _display(trace.f_a_hat[:, j - 1], notes))
        if bl is not None:
            ax.fill_between(t_c, lo, hi, color="C1", alpha=_BAND_ALPHA, linewidth=0,
                            label=f"estimate (min\u2013max per {bl})")
        _line(ax, t, trace.f_a[:, j - 1], notes, color="C0", linewidth=2.6, label="actual fault")
        ax.plot(t_c, mean, color="#e8590c", linewidth=1.0,
                label="estimate (every sample)" if bl is None else f"estimate, {bl} mean")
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
    bl = None if _per_sample(trace) else _bin_label(trace)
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
