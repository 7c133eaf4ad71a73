"""The columns of a campaign's Parquet dataset (DIR/runs, DIR/joints) and their Arrow types.

Every run of a campaign is one row of ``runs`` and ``n_joints`` rows of ``joints``; a ``joints``
row repeats its run's columns. The axis columns (AXES, then one column per dotted-path axis, named
by its path) come first; then what the run measured. Everything here is a function of the run's
axes and seed alone (no wall times: those are in DIR/timing), so the dataset is the same, byte for
byte, whatever the number of workers and the order in which chunks finish.
"""
from __future__ import annotations

from pathlib import Path

import pyarrow as pa

# the standard axes, always present (a campaign that does not vary one writes the base's value)
AXES = {
    "base": pa.string(),             # the base scenario (shipped name or path as the campaign wrote it)
    "controller": pa.string(),       # dftc | dftc_nocomp | pid | smc | computed_torque
    "observer": pa.string(),         # an observer level: local | torque_sensor | model_based | momentum | truth | a plugin's
    "regime": pa.string(),           # paper | practical (the DFTC gain regime)
    "gains": pa.string(),            # file | tuned (studies/tuned_gains.py)
    "preset": pa.string(),           # ideal | realistic
    "seed": pa.int64(),              # the scenario seed (model draws and noise)
    "fault_kind": pa.string(),       # none | base | a library kind (components/faults.py)
    "fault_joint": pa.int64(),       # 1-based; null for none
    "fault_magnitude": pa.float64(), # the kind's own parameter (spec.MAGNITUDE); null for kinds without one
    "fault_onset": pa.float64(),     # s; for none: where the recovery window is measured from
}

RUN = {
    "run_id": pa.int64(),            # 0..N-1, the run's place in the campaign's expansion
    "chunk": pa.int64(),             # the task that ran it
    "scenario": pa.string(),         # the run's scenario name
    "run": pa.int64(),               # the noise realisation (0; calibration runs use 1..K)
    "n_joints": pa.int64(),
    "error": pa.string(),            # a run whose scenario could not be built: why (else null)
    "completed": pa.bool_(),         # the run did not diverge
    "message": pa.string(),          # where and why it stopped (metrics.json "message")
    "t_end": pa.float64(),           # s, the last control sample
    "simulated_time": pa.float64(),  # s
    "dt": pa.float64(),
    "control_period": pa.float64(),
    "record_period": pa.float64(),
    "duration": pa.float64(),
    "calibration_runs": pa.int64(),  # fault-free runs that set the thresholds (fdi.calibration_runs)
    "calibrated": pa.bool_(),        # thresholds exist (no calibration run diverged)
    "detection_skipped": pa.string(),# why there is no detection (else null)
    "isolated_joint": pa.int64(),    # fdi.detect; null: none
    "false_alarms": pa.int64(),      # alarm episodes on healthy joints or before the own onset
    "monitored_s": pa.float64(),     # s of the run judged for alarms (t >= fdi.arm_after)
    "faulty_joint": pa.int64(),      # the joint of the first fault; null without faults
    "detected": pa.bool_(),          # the faulty joint alarmed at or after its onset (null: no fault or not calibrated)
    "isolated_correctly": pa.bool_(),# isolated_joint == faulty_joint (null: no fault or not calibrated)
    "detection_delay": pa.float64(), # s, of the faulty joint
    "estimate_nrmse": pa.float64(),  # fault_estimate_nrmse of the faulty joint
    "estimate_nrmse_null": pa.string(),  # why estimate_nrmse is null (nulls.py), else null
    "recovery_from": pa.float64(),   # s: fault_onset + recovery.time
    "recovery_error": pa.float64(),  # rad: max over joints and t >= recovery_from of |q_d - q|; null if diverged
    "recovery_error_null": pa.string(),  # why recovery_error is null (nulls.py), else null
    "recovered": pa.bool_(),         # completed and recovery_error <= recovery.tolerance
}

JOINT = {
    "joint": pa.int64(),
    # metrics.json "joints" (metrics.joint_metrics)
    "faulty": pa.bool_(),
    "joint_fault_onset": pa.float64(),  # metrics.json's fault_onset: this joint's own earliest onset
    "tracking_rmse_pre": pa.float64(),
    "tracking_rmse_post": pa.float64(),
    "tracking_max_post": pa.float64(),
    "fault_estimate_rmse": pa.float64(),
    "fault_estimate_nrmse": pa.float64(),
    "fault_settling_time": pa.float64(),
    "coupling_rms": pa.float64(),
    "torque_rms": pa.float64(),
    "torque_tv": pa.float64(),
    # metrics.json "windows"
    "pre_start": pa.float64(),
    "pre_end": pa.float64(),
    "post_start": pa.float64(),
    "transient_start": pa.float64(),
    "transient_end": pa.float64(),
    # metrics.json "detection" "joints"
    "threshold": pa.float64(),
    "first_alarm": pa.float64(),
    "joint_detection_delay": pa.float64(),
    # recovery of this joint
    "joint_recovery_error": pa.float64(),
    "joint_recovered": pa.bool_(),
}

TIMING = {
    "run_id": pa.int64(),
    "chunk": pa.int64(),
    "wall_time_s": pa.float64(),      # the run's share of its simulate_many call
    "chunk_wall_s": pa.float64(),     # the whole task on its worker (building, simulating, measuring)
    "steps": pa.int64(),              # plant steps simulated for this run
    "calibration_steps": pa.int64(),  # plant steps of the chunk's calibration runs (on the chunk's first row)
    "chunk_simulate_s": pa.float64(), # of chunk_wall_s, the time in simulate_many (on the chunk's first row)
    "worker": pa.string(),
}


def axis_type(values) -> pa.DataType:
    """The Arrow type of a dotted-path axis from its values: bool, int64, float64 or string."""
    if all(isinstance(v, bool) for v in values):
        return pa.bool_()
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return pa.int64()
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return pa.float64()
    return pa.string()


def schemas(extra: dict[str, pa.DataType]) -> tuple[pa.Schema, pa.Schema]:
    """(runs, joints) schemas with the dotted-path axes ``extra`` (path -> type) after AXES."""
    clash = sorted(set(extra) & (set(AXES) | set(RUN) | set(JOINT)))
    if clash:
        raise ValueError(f"axes.{clash[0]}: the name of a dataset column; a dotted-path axis is named by its path")
    axes = [*AXES.items(), *extra.items()]
    runs = pa.schema([*axes, *RUN.items()])
    joints = pa.schema([*axes, *RUN.items(), *JOINT.items()])
    return runs, joints


TIMING_SCHEMA = pa.schema(list(TIMING.items()))


def to_pandas(table: pa.Table):
    """``table`` as a pandas DataFrame with the types it was written with: int64 and bool columns stay
    integers and booleans where they hold nulls (pandas ``Int64`` and ``boolean``, null as ``pd.NA``),
    strings are ``string``; float64 stays float64 (null as NaN)."""
    import pandas as pd
    mapping = {pa.int64(): pd.Int64Dtype(), pa.bool_(): pd.BooleanDtype(), pa.string(): pd.StringDtype()}
    return table.to_pandas(types_mapper=mapping.get)


def read_dataframe(out, part: str = "runs"):
    """A campaign's ``part`` (runs, joints or timing) in ``out`` as to_pandas gives it, sorted by run id (and joint)."""
    from dftc.studies.campaign.store import PARTS, Store
    if part not in PARTS:
        raise ValueError(f"part: must be one of {', '.join(PARTS)}, got {part!r}")
    if not any((Path(out) / part).glob("part-*.parquet")):
        raise ValueError(f"out: {str(out)!r} holds no campaign results ({part}/part-*.parquet)")
    return to_pandas(Store(out).read(part))
