"""``dftc tune replay DIR TRIAL``: every run of one trial again, its rows checked bit for bit.

The tune is rebuilt from DIR/tune.json (its digest must still match: the base scenarios and the
code that fills them unchanged), the trial's parameters read from its generation's proposals, and
each of its chunks simulated again in this process by the code a worker runs (campaign/work.py);
the rows are compared with the stored ones column by column, and the objective recomputed.
"""
from __future__ import annotations

import pyarrow.parquet as pq

from dftc.components import registry
from dftc.io.schema import ScenarioError
from dftc.io.textio import show
from dftc.studies.campaign import expand
from dftc.studies.campaign.store import part_name
from dftc.studies.campaign.work import run_chunk
from dftc.studies.tune.spec import from_dict
from dftc.studies.tune.store import TuneStore

BASE = "base"


def tune_of(store: TuneStore):
    manifest = store.manifest()
    if manifest is None:
        raise ScenarioError(f"DIR: {show(str(store.dir), 200)} holds no tune (no tune.json)")
    try:
        tune = from_dict(manifest["tune"], manifest.get("source", "<dict>"))
    except (KeyError, TypeError):
        raise ScenarioError(f"DIR: {show(str(store.dir), 200)}/tune.json has no tuning file in it") from None
    if tune.digest() != manifest["digest"]:
        raise ScenarioError(f"DIR: the tune in {show(str(store.dir), 200)} no longer builds the same trials "
                            "(its base scenarios or their defaults changed since it ran)")
    return tune


def params_of(store: TuneStore, tune, trial) -> dict:
    if trial == BASE:
        return {}
    g = trial // tune.generation
    proposals = store.generation(g) if 0 <= g < tune.generations() else None
    for p in proposals or ():
        if p["number"] == trial:
            return p["params"]
    raise ScenarioError(f"TRIAL: no trial {trial} in {show(str(store.dir), 200)} (trials 0..{tune.trials - 1} "
                        "that were proposed, or 'base')")


def replay(out, trial, held_out: bool = False) -> dict:
    """Re-run trial ``trial`` (a number, or "base": the file's own gains) of the tune in ``out``.
    Returns {"trial", "runs", "mismatches" (["chunk K: column", ...]), "objective" (recomputed),
    "stored_objective"}."""
    import pyarrow as pa
    from dftc.studies.tune.trials import result_from, trial_campaign
    store = TuneStore(out)
    tune = tune_of(store)
    params = params_of(store, tune, trial)
    c = trial_campaign(tune.held_out if held_out else tune.campaign, trial, params)
    folder = store.trial_dir(trial, held_out)
    stored = store.result(trial, held_out)
    if stored is None:
        raise ScenarioError(f"TRIAL: trial {trial} has not finished in {show(str(store.dir), 200)}; nothing to compare")
    rows = expand.runs(c)
    mismatches, tables = [], {"runs": [], "joints": []}
    components = registry.portable()
    for k, ids in enumerate(expand.chunks(c, rows)):
        got = run_chunk(c, k, [(r, rows[r]) for r in ids], frozenset(), components)
        for part in ("runs", "joints"):
            want = pq.read_table(folder / part / part_name(k)).replace_schema_metadata(None)
            have = got[part].replace_schema_metadata(None)
            tables[part].append(have)
            for name in have.column_names:
                if name not in want.column_names or not have.column(name).equals(want.column(name)):
                    mismatches.append(f"chunk {k}: {part}.{name}")
    runs = pa.concat_tables(tables["runs"]).sort_by("run_id").to_pylist()
    joints = pa.concat_tables(tables["joints"]).sort_by([("run_id", "ascending"), ("joint", "ascending")]).to_pylist()
    again = result_from(tune, c, runs, joints, trial, params)
    return {"trial": trial, "runs": len(rows), "mismatches": mismatches, "objective": again["objective"],
            "stored_objective": stored["objective"]}
