"""``dftc export``: a run folder written by ``dftc run`` (trace.npz, metrics.json) as one CSV, Parquet
or MATLAB file. Columns ``t`` and ``<signal>[<joint>]`` (io/trace.py Trace.columns); Parquet keeps the
run's metadata and metrics in its schema metadata (key ``dftc``, JSON); MATLAB holds ``t``, each signal
as an (N, n_joints) array, ``metadata`` and ``metrics`` (JSON text)."""
from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from dftc.io.atomic import replacing
from dftc.io.schema import show
from dftc.io.trace import Trace
from dftc.studies.outputs import OutputError

FORMATS = {"csv": ".csv", "parquet": ".parquet", "mat": ".mat"}


def read_run(run_dir: str | Path) -> tuple[Trace, dict]:
    """(Trace, metrics) of a folder written by ``dftc run``; OutputError naming RUN_DIR otherwise."""
    d = Path(run_dir)
    where = show(str(d), 200)
    if not d.is_dir():
        raise OutputError(f"RUN_DIR: {where} is not a folder (one that dftc run wrote: OUT/<scenario name>)")
    if not (d / "trace.npz").is_file():
        raise OutputError(f"RUN_DIR: {where} has no trace.npz (a folder that dftc run wrote: OUT/<scenario name>)")
    try:
        trace = Trace.load(d / "trace.npz")
        metrics = json.loads((d / "metrics.json").read_text(encoding="utf-8")) if (d / "metrics.json").is_file() else {}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        why = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        raise OutputError(f"RUN_DIR: {where}: cannot read its trace.npz or metrics.json ({why})") from None
    return trace, metrics


def export(run_dir: str | Path, fmt: str, out: str | Path | None = None) -> Path:
    """Write the run in ``run_dir`` as ``fmt`` (csv, parquet, mat) into ``out`` (default: RUN_DIR/trace.<fmt>)."""
    if fmt not in FORMATS:
        raise OutputError(f"--format: must be one of {', '.join(FORMATS)}, got {show(fmt)}")
    trace, metrics = read_run(run_dir)
    path = Path(out) if out is not None else Path(run_dir) / f"trace{FORMATS[fmt]}"
    if path.is_dir():
        raise OutputError(f"--out: {show(str(path), 200)} is a folder; name the file to write")
    if not path.parent.is_dir():
        raise OutputError(f"--out: the folder of {show(str(path), 200)} does not exist")
    columns = {"t": np.asarray(trace.t, dtype=float), **trace.columns()}
    with replacing(path) as tmp:
        if fmt == "csv":
            _csv(tmp, columns)
        elif fmt == "parquet":
            _parquet(tmp, columns, {"metadata": trace.metadata(), "metrics": metrics})
        else:
            import scipy.io
            scipy.io.savemat(tmp, {"t": columns["t"], **{k: np.asarray(v) for k, v in trace.signals.items()},
                                   "metadata": _mat_meta(trace.metadata()), "metrics": json.dumps(metrics)},
                             do_compression=True, oned_as="column")
    return path


def _csv(path: Path, columns: dict) -> None:
    """A header line, then one line per sample: every float with 17 significant digits (it reads back the same)."""
    data = np.column_stack(list(columns.values()))
    with open(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(",".join(columns) + "\n")
        np.savetxt(fh, data, fmt="%.17g", delimiter=",")


def _parquet(path: Path, columns: dict, meta: dict) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq
    table = pa.table(columns).replace_schema_metadata({"dftc": json.dumps(meta)})
    pq.write_table(table, path)


def _mat_meta(meta: dict) -> dict:
    """The metadata as a MATLAB struct: numbers as doubles, lists as row vectors."""
    return {k: np.asarray(v, dtype=float) if isinstance(v, list) else v for k, v in meta.items()}
