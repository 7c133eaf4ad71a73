"""Write one run's files: metrics.json, trace.npz and its figures, each atomically (io/atomic.py);
check an output folder before anything is simulated."""
from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from dftc.io.atomic import replacing, write_text
from dftc.analysis.metrics import run_metrics
from dftc.io.trace import Trace


class OutputError(ValueError):
    """An output folder that cannot be created or written; the message names the option."""


def prepare_output(out_dir: str | Path, names=(), option: str = "--out") -> Path:
    """Create ``out_dir`` and ``out_dir/<name>`` for every name, and check that a file can be written in
    each, before any run starts; raises OutputError with one line naming ``option``."""
    out = Path(out_dir)
    for d in (out, *(out / n for n in names)):
        try:
            if d.exists() and not d.is_dir():
                raise OutputError(f"{option}: {str(d)!r} exists and is not a folder")
            d.mkdir(parents=True, exist_ok=True)
            fd, probe = tempfile.mkstemp(prefix=".write-check.", dir=d)
            os.close(fd)
            os.unlink(probe)
        except OSError as exc:
            raise OutputError(f"{option}: cannot write into {str(d)!r} ({exc.strerror or exc})") from None
    return out


def json_safe(x):
    """JSON has no NaN: write null instead."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
    if isinstance(x, list):
        return [json_safe(v) for v in x]
    return x


def detection(trace: Trace, fault_free, settings: dict) -> dict:
    """The ``detection`` entry of metrics.json: fdi.report against the thresholds of the fault-free
    run(s) (one Trace or a list), or, when the runs are too short or one diverged, why there is none."""
    from dftc.analysis import fdi
    try:
        return {**fdi.report(trace, fault_free, settings), "settings": dict(settings)}
    except ValueError as exc:
        return {"skipped": str(exc), "settings": dict(settings)}


def thinned(trace: Trace, every: int) -> Trace:
    """What the same run recording every ``every``-th control sample writes (samples 0, every, ...;
    its tallies, which make its metrics those of every sample), from a run that recorded every sample
    and tallied (engine/watch.py ``Watch.tally_all``)."""
    from dftc.engine import tally as T
    if every == 1:
        return trace
    if trace.tally is None or trace.record_period != trace.control_period:
        raise ValueError("thinned: the run must record every control sample and tally (Watch.tally_all)")
    tally = {k: v.copy() for k, v in trace.tally.items()}
    tally["run"][T.EVERY] = every
    return replace(trace, record_period=trace.record_period * every, t=trace.t[::every],
                   signals={k: v[::every] for k, v in trace.signals.items()}, tally=tally)


def write_run(trace: Trace, out_dir: str | Path, figures: bool = True, fault_free=None,
              fdi_settings: dict | None = None, record_every: int = 1) -> dict:
    """Write ``DIR/<scenario>/{metrics.json, trace.npz, *.png}``; returns the metrics. With the run's
    fault-free run(s) (a Trace or a list of them: fdi.calibration_runs), metrics.json also holds
    its fault detection (``detection``, analysis/fdi.py). ``record_every`` > 1: trace.npz and
    metrics.json are those of ``thinned(trace, record_every)`` (the same metrics), the figures still
    drawn from every sample."""
    d = Path(out_dir) / trace.scenario
    d.mkdir(parents=True, exist_ok=True)
    kept = thinned(trace, record_every)
    m = run_metrics(kept)
    if fault_free is not None:
        m["detection"] = detection(kept, fault_free, fdi_settings)
    m = json_safe(m)
    with replacing(d / "trace.npz") as tmp:
        kept.save(tmp)
    write_text(d / "metrics.json", json.dumps(m, indent=2) + "\n")
    if figures:
        from dftc.figures.plots import FILENAMES, plot_errors_and_torques, plot_fault_estimates, plot_tracking
        for name, plot in zip(FILENAMES, (plot_fault_estimates, plot_tracking, plot_errors_and_torques)):
            with replacing(d / name) as tmp:
                plot(trace, tmp)
        if not senses_exactly(trace):
            from dftc.figures.sensing_plot import FILENAME, plot_sensing
            plot_sensing(trace, d / FILENAME)
    return m


def senses_exactly(trace: Trace) -> bool:
    """Every module read its joint exactly and every actuator delivered its command (the ideal
    preset): then sensing.png would show nothing."""
    s = trace.signals
    return all(np.array_equal(s[a], s[b], equal_nan=True)
               for a, b in (("q_sensed", "q"), ("dq_sensed", "dq"), ("u_actuator", "u"),
                            ("tau_s_sensed", "tau_s")) if a in s and b in s)
