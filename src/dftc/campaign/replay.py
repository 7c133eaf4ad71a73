"""``dftc campaign replay DIR RUN``: one run of a campaign again, from its recorded axes and seed.

The campaign is rebuilt from the manifest (DIR/campaign.json holds it as parsed); its digest must equal the manifest's (the base
scenarios and the code that fills them unchanged). The run and its calibration runs are simulated
again, its trace, metrics.json and figures written to DIR/replay/, and its rows compared with the
dataset's, column by column: a replay reproduces the rows bit for bit.
"""
from __future__ import annotations

from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from ..batch import simulate_many
from ..outputs import prepare_output, write_run
from ..reproduce import fault_free_runs
from ..schema import ScenarioError
from ..textio import show
from . import expand
from .columns import schemas
from .rows import calibration, combined, measure
from .spec import from_dict
from .store import Store
from .work import extra_types


def campaign_of(store: Store):
    """The campaign that DIR holds, rebuilt from its copy; ScenarioError if it does not match."""
    manifest = store.manifest()
    if manifest is None:
        raise ScenarioError(f"DIR: {show(str(store.dir), 200)} holds no campaign (no campaign.json)")
    try:
        c = from_dict(manifest["campaign"], manifest.get("source", "<dict>"))
    except (KeyError, TypeError):
        raise ScenarioError(f"DIR: {show(str(store.dir), 200)}/campaign.json has no campaign in it") from None
    if c.digest() != manifest["digest"]:
        raise ScenarioError(f"DIR: the campaign in {show(str(store.dir), 200)} no longer builds the same runs "
                            "(its base scenarios or their defaults changed since it ran)")
    return c, manifest


def _stored(store: Store, part: str, run_id: int) -> pa.Table:
    files = sorted((store.dir / part).glob("part-*.parquet"))
    tables = [t for t in (pq.read_table(f, filters=[("run_id", "=", run_id)]) for f in files) if t.num_rows]
    if not tables:
        return None
    t = pa.concat_tables(tables)
    return t.sort_by([("joint", "ascending")]) if part == "joints" else t


def replay(out: str | Path, run_id: int, replay_dir: str | Path | None = None, figures: bool = True) -> dict:
    """Re-run run ``run_id`` of the campaign in ``out``. Returns {"run_id", "scenario", "folder",
    "compared" (whether the dataset has the row), "mismatches" (column names), "completed"}."""
    store = Store(out)
    c, manifest = campaign_of(store)
    if isinstance(run_id, bool) or not isinstance(run_id, int) or not 0 <= run_id < manifest["runs"]:
        raise ScenarioError(f"RUN: must be a run id in [0, {manifest['runs'] - 1}], got {run_id!r}")
    axes = expand.runs(c)[run_id] if c.mode == "grid" else expand.sample(c, run_id)
    sc = expand.scenario_of(c, axes, run_id)
    cal = fault_free_runs(sc)
    folder = Path(replay_dir) if replay_dir is not None else store.dir / "replay"
    prepare_output(folder, option="--replay-out")
    traces = simulate_many([sc, *cal], threads=1)
    trace, cal_traces = traces[0], traces[1:]
    thr, why = combined([calibration(t, x.fdi) for t, x in zip(cal_traces, cal)])
    stored_runs = _stored(store, "runs", run_id)
    chunk = stored_runs["chunk"][0].as_py() if stored_runs is not None else -1
    run_row, joint_rows = measure(axes, run_id, chunk, sc, trace, thr, why, expand.recovery_from(c, axes),
                                  c.recovery["tolerance"])
    write_run(trace, folder, figures=figures, fault_free=list(cal_traces), fdi_settings=sc.fdi)
    run_schema, joint_schema = schemas(extra_types(c))
    mine = {"runs": pa.Table.from_pylist([run_row], schema=run_schema),
            "joints": pa.Table.from_pylist(joint_rows, schema=joint_schema)}
    mismatches, compared = [], stored_runs is not None
    for part in ("runs", "joints"):
        theirs = stored_runs if part == "runs" else _stored(store, "joints", run_id)
        if theirs is None:
            compared = False
            continue
        theirs = theirs.replace_schema_metadata(None)
        for name in mine[part].column_names:
            a, b = mine[part].column(name), theirs.column(name) if name in theirs.column_names else None
            if b is None or not a.equals(b.cast(a.type)) or not _same_bits(a, b):
                mismatches.append(f"{part}.{name}")
    return {"run_id": run_id, "scenario": sc.name, "folder": str(folder / sc.name), "compared": compared,
            "mismatches": mismatches, "completed": trace.completed}


def _same_bits(a, b) -> bool:
    """Float columns equal bit for bit (equals() already compares values exactly; this also tells
    -0.0 from 0.0)."""
    if not pa.types.is_floating(a.type):
        return True
    x = pc.cast(a, pa.float64()).to_numpy(zero_copy_only=False)
    y = pc.cast(b, pa.float64()).to_numpy(zero_copy_only=False)
    return x.tobytes() == y.tobytes()
