"""What the loop tallies of one run (engine/tally.py): made from its scenario and its ``Watch``.

The breakpoints are the bounds of the metrics' windows (analysis/metrics.py): SETTLE_FROM, and
for each fault onset o, o and o + POST_DELAY, and o + POST_DELAY passed strictly (a transient
window ends there, closed), of the run's own faults and of those in ``Watch.windows_of``; and
each time of ``Watch.since``. The FDI residual is the scenario's ``[fdi]`` filter, with the
coefficient fdi.residual takes for a run recorded at every sample.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dftc.engine import tally as T
from dftc.engine.inputs import Tally

SETTLE_FROM = 1.0       # s: the pre window starts after the initial transient
POST_DELAY = 1.0        # s after an onset: where a post window starts and a transient window ends
SETTLE_FRACTION = T.SETTLE_FRACTION


@dataclass(frozen=True)
class Watch:
    """How a run is judged beyond its own scenario, so that the loop tallies it.

    ``thresholds``: sets of per-joint detection thresholds (from its calibration runs) that its
    alarms are tallied against; ``windows_of``: the fault onsets of another run whose windows it
    is judged over too (a fault-free twin, ``run_metrics(twin, windows_of=faulty)``); ``since``:
    times from which it is judged (a campaign's recovery); ``tally_all``: tally it even where it
    records every sample, whose metrics come from the samples (a check of the tallies)."""

    thresholds: tuple = ()
    windows_of: tuple = ()
    since: tuple = ()
    tally_all: bool = False


def twin_watch(faults) -> Watch:
    """The Watch of a fault-free twin judged over the windows of a run with ``faults`` (scenario tables)."""
    return Watch(windows_of=tuple(float(f["onset"]) for f in faults))


def own_onsets(fault_joints, fault_onsets) -> dict[int, float]:
    """Earliest fault onset of each faulty joint (1-based joint -> onset, s)."""
    out: dict[int, float] = {}
    for j, onset in zip(fault_joints, fault_onsets):
        out[int(j)] = min(float(onset), out.get(int(j), np.inf))
    return out


def breakpoints(onsets, since=()) -> np.ndarray:
    """(B, 2): the sorted breakpoints (time, 1 if passed strictly) of these onsets and times."""
    pts = {(SETTLE_FROM, 0.0)}
    for o in onsets:
        o = float(o)
        pts |= {(o, 0.0), (o + POST_DELAY, 0.0), (o + POST_DELAY, 1.0)}
    pts |= {(float(s), 0.0) for s in since}
    return np.array(sorted(pts), dtype=float).reshape(-1, 2)


def residual_alpha(n_samples: int, ctrl_every: int, dt: float, filter_s: float) -> float:
    """fdi.residual's filter coefficient for the samples of a whole run at ``ctrl_every * dt``
    (1: unfiltered)."""
    if filter_s == 0 or n_samples < 2:
        return 1.0
    step = np.float64((n_samples - 1) * ctrl_every * dt) / (n_samples - 1)
    return float(-np.expm1(-step / filter_s))


def tally_inputs(b, watch: Watch | None, every: int) -> Tally:
    """The Tally record of built scenario ``b`` (engine/build.py), judged as ``watch`` says,
    recorded every ``every`` samples."""
    watch = watch or Watch()
    sc, n = b.scenario, b.plant.n
    joints, onsets = [f["joint"] for f in sc.faults], [float(f["onset"]) for f in sc.faults]
    own = own_onsets(joints, onsets)
    dt, ctrl_every = float(sc.simulation["dt"]), int(b.ctrl_every)
    n_samples = (b.n_steps + ctrl_every - 1) // ctrl_every
    ahead = 0 if not own else max(0, int(np.floor(min(own.values()) / (ctrl_every * dt))) - 1)
    return new_tally(n, own, breakpoints(onsets + [float(o) for o in watch.windows_of], watch.since),
                     watch.thresholds, residual_alpha(n_samples, ctrl_every, dt, float(sc.fdi["filter"])),
                     sc.fdi, max(0, n_samples - ahead), every, watch.tally_all)


def new_tally(n: int, own: dict, breaks: np.ndarray, thresholds, alpha: float, fdi: dict, cap: int,
              every: int, tally_all: bool = False) -> Tally:
    """A Tally record with its outputs at their starting values: ``own`` each faulty joint's own
    onset (1-based joint -> s), ``breaks`` the breakpoints, ``thresholds`` sets of n, ``alpha``
    the residual's coefficient, ``fdi`` the [fdi] table, ``cap`` the settling stacks' height.
    The loop tallies only a run that skips samples (``every`` > 1), or every run with ``tally_all``:
    one recorded at every sample is measured from its samples, and tallying it would only cost time."""
    onsets = np.full(n, np.inf)
    for j, o in own.items():
        onsets[j - 1] = o
    sets = np.zeros((len(thresholds), n))
    for m, thr in enumerate(thresholds):
        thr = np.asarray(thr, dtype=float).reshape(-1)
        if thr.shape != (n,):
            raise ValueError(f"watch.thresholds[{m}]: {thr.size} thresholds for an arm of {n} joints")
        sets[m] = thr
    active = every > 1 or tally_all
    spec = np.zeros(T.P)
    spec[[T.ALPHA, T.ARM_AFTER, T.FIRST_ONSET, T.FILTER, T.ROWS, T.CAP, T.ACTIVE]] = (
        alpha, float(fdi["arm_after"]), min(own.values(), default=np.inf), float(fdi["filter"]), len(own),
        cap if active else 0, float(active))
    segments = np.zeros((breaks.shape[0] + 1, n, T.K))
    for k in range(5):
        segments[:, :, T.slot(k) + T.INV] = T.START_INV
    joints = np.zeros((n, T.J))
    joints[:, T.TV_INV] = T.START_INV
    joints[:, [T.FIRST_AFTER, T.SETTLED]] = np.nan
    for row, j in enumerate(sorted(own)):
        joints[j - 1, T.ROW] = row
    alarms = np.zeros((sets.shape[0], n, T.A))
    alarms[:, :, [T.FIRST, T.AT_OWN, T.AT_FIRST]] = np.nan
    run = np.zeros(T.R)
    run[[T.T_FIRST, T.T_LAST, T.STEP_LAST]] = np.nan
    run[T.EVERY] = every
    return Tally(breaks, onsets, spec, sets, segments, joints, alarms, run)
