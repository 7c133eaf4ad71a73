"""``dftc campaign replay DIR RUN``: one run of a campaign again, from its recorded axes and seed.

The campaign is rebuilt from the manifest (DIR/campaign.json holds it as parsed); its digest must
equal the manifest's (the base scenarios and the code that fills them unchanged). The run and its
calibration runs are simulated again as a chunk of their own, by the code a worker runs; its trace,
metrics.json and figures are written to DIR/replay/, and its rows compared with the dataset's,
column by column: a replay reproduces the rows bit for bit.
"""
from __future__ import annotations

from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from dftc.studies.outputs import prepare_output, write_run
from dftc.io.schema import ScenarioError
from dftc.io.textio import show
from dftc.studies.campaign import expand
from dftc.studies.campaign.spec import from_dict
from dftc.studies.campaign.store import Store
from dftc.studies.campaign.work import run_chunk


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
    """Re-run run ``run_id`` of the campaign in ``out`` as a chunk of its own (work.run_chunk, what a
    worker runs). Returns {"run_id", "scenario", "folder" (None if its scenario cannot be built),
    "compared" (whether the dataset has the row), "mismatches" (column names), "completed"}."""
    store = Store(out)
    c, manifest = campaign_of(store)
    if isinstance(run_id, bool) or not isinstance(run_id, int) or not 0 <= run_id < manifest["runs"]:
        raise ScenarioError(f"RUN: must be a run id in [0, {manifest['runs'] - 1}], got {run_id!r}")
    axes = expand.runs(c)[run_id] if c.mode == "grid" else expand.sample(c, run_id)
    stored = {part: _stored(store, part, run_id) for part in ("runs", "joints")}
    chunk = stored["runs"]["chunk"][0].as_py() if stored["runs"] is not None else -1
    folder = Path(replay_dir) if replay_dir is not None else store.dir / "replay"
    prepare_output(folder, option="--out")
    mine = run_chunk(c, chunk, [(run_id, axes)], frozenset({run_id}))
    row = mine["runs"].to_pylist()[0]
    written = None
    if run_id in mine["traces"]:
        trace, calibration, settings = mine["traces"][run_id]
        write_run(trace, folder, figures=figures, fault_free=calibration, fdi_settings=settings)
        written = str(folder / trace.scenario)
    mismatches = [f"{part}.{name}" for part in ("runs", "joints") if stored[part] is not None
                  for name in mine[part].column_names if not _same(mine[part], stored[part], name)]
    return {"run_id": run_id, "scenario": row["scenario"], "folder": written,
            "compared": all(t is not None for t in stored.values()), "mismatches": mismatches,
            "completed": row["completed"]}


def _same(mine: pa.Table, theirs: pa.Table, name: str) -> bool:
    """Column ``name`` equal in both, floats bit for bit (equals() compares values exactly; the bits
    also tell -0.0 from 0.0)."""
    if name not in theirs.column_names:
        return False
    a, b = mine.column(name), theirs.column(name)
    if not a.type.equals(b.type) or not a.equals(b):
        return False
    if not pa.types.is_floating(a.type):
        return True
    return (pc.fill_null(a, 0.0).to_numpy().tobytes() == pc.fill_null(b, 0.0).to_numpy().tobytes())
