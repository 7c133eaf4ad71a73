"""A campaign's folder: the manifest, the Parquet parts written chunk by chunk, what is done.

DIR/campaign.json   the manifest: the campaign's digest, its runs and chunks, the campaign as parsed
DIR/campaign.toml   a copy of the campaign file (when it came from one)
DIR/runs/part-K.parquet, DIR/joints/part-K.parquet, DIR/timing/part-K.parquet   chunk K
DIR/traces/<run name>/   trace.npz and metrics.json of the runs kept (--keep-traces)

Every file is written beside its place and renamed into it (io/atomic.py), so a reader never sees a
half-written one. A chunk is done when its parts exist, are readable Parquet files stamped with
this campaign's digest, the chunk and the dataset FORMAT, and its runs part holds that chunk's
runs; the runs part is written last. Anything else (a part of another campaign or format, a torn
copy, a missing joints part) is removed and the chunk run again, so in the end every run appears
exactly once.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from dftc import __version__
from dftc.io.atomic import replacing, write_text
from dftc.io.schema import ScenarioError
from dftc.io.textio import show

FORMAT = 3        # of the parts' rows: a part of another format is run again (raise it when rows change)
PARTS = ("runs", "joints", "timing")
RESULTS = (*PARTS, "traces", "summary.json", "report.md", "figures")


def part_name(chunk: int) -> str:
    return f"part-{chunk:06d}.parquet"


def _stamp(digest: str, chunk: int) -> dict:
    """What every part of a chunk carries in its Parquet metadata: the campaign, the chunk, the format."""
    return {b"dftc.studies.campaign": digest.encode(), b"dftc.chunk": str(chunk).encode(), b"dftc.format": str(FORMAT).encode()}


class Store:
    """The folder of one campaign."""

    def __init__(self, out: str | Path):
        self.dir = Path(out)

    @property
    def manifest_path(self) -> Path:
        return self.dir / "campaign.json"

    def manifest(self) -> dict | None:
        try:
            return json.loads(self.manifest_path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return None
        except (OSError, ValueError) as exc:
            raise ScenarioError(f"--out: {show(str(self.manifest_path), 200)} is not a campaign manifest ({exc})") \
                from None

    def open(self, campaign, source_text: str | None, chunks: list[list[int]], restart: bool = False) -> dict:
        """Start or resume: write the manifest, or check that the folder holds this very campaign.
        A different campaign is refused (ScenarioError naming --out) unless ``restart``, which
        removes its results first."""
        digest = campaign.digest()
        old = self.manifest()
        if old is None and any((self.dir / p).exists() for p in PARTS):
            if not restart:
                raise ScenarioError(f"--out: {show(str(self.dir), 200)} holds campaign results without a manifest; "
                                    "use another folder, or --restart to remove them")
        if old is not None and old.get("digest") != digest:
            if not restart:
                raise ScenarioError(f"--out: {show(str(self.dir), 200)} holds campaign {old.get('name')!r} "
                                    f"({str(old.get('digest'))[:12]}), which differs from this file "
                                    f"({digest[:12]}); use another folder, or --restart to discard its results")
        if restart and (old is None or old.get("digest") != digest):
            self.clear()
            old = None
        for p in PARTS:
            (self.dir / p).mkdir(parents=True, exist_ok=True)
        manifest = {"format": FORMAT, "name": campaign.name, "digest": digest, "dftc": __version__,
                    "source": campaign.source, "runs": sum(len(c) for c in chunks), "chunks": len(chunks),
                    "chunk_runs": [[c[0], len(c)] for c in chunks], "campaign": campaign.raw}
        if old is None and source_text is not None:
            write_text(self.dir / "campaign.toml", source_text)
        if old != manifest:           # new, or written by an older dftc for the same campaign
            write_text(self.manifest_path, json.dumps(manifest, indent=1) + "\n")
        return manifest

    def clear(self) -> None:
        for name in (*RESULTS, "campaign.json", "campaign.toml"):
            p = self.dir / name
            if p.is_dir():
                shutil.rmtree(p)
            elif p.exists():
                p.unlink()

    def done(self, digest: str, chunks: list[list[int]]) -> set[int]:
        """The chunks whose results are complete; removes torn or foreign parts and stray temporaries."""
        for p in PARTS:
            for tmp in (self.dir / p).glob(".part-*"):
                tmp.unlink(missing_ok=True)
        out = set()
        for k, ids in enumerate(chunks):
            if self._complete(k, ids, digest):
                out.add(k)
            else:
                for p in PARTS:
                    (self.dir / p / part_name(k)).unlink(missing_ok=True)
        return out

    def _complete(self, k: int, ids: list[int], digest: str) -> bool:
        for p in PARTS:
            path = self.dir / p / part_name(k)
            if not path.exists():
                return False
            try:
                meta = pq.read_metadata(path)
            except (OSError, pa.ArrowException):
                return False
            if {key: (meta.metadata or {}).get(key) for key in _stamp(digest, k)} != _stamp(digest, k):
                return False
        try:
            got = pq.read_table(self.dir / "runs" / part_name(k), columns=["run_id"]).column(0).to_pylist()
        except (OSError, pa.ArrowException):
            return False
        return got == list(ids)

    def write_chunk(self, result: dict, digest: str) -> None:
        """The chunk's parts, each atomically; the runs part last (it marks the chunk done)."""
        k = result["chunk"]
        for p in ("joints", "timing", "runs"):
            table = result[p].replace_schema_metadata({**(result[p].schema.metadata or {}), **_stamp(digest, k)})
            path = self.dir / p / part_name(k)
            with replacing(path) as tmp:
                pq.write_table(table, tmp)

    def read(self, part: str = "runs") -> pa.Table:
        """Every part of ``part`` in one table, sorted by run id (and joint)."""
        files = sorted((self.dir / part).glob("part-*.parquet"))
        if not files:
            return pa.table({})
        table = pa.concat_tables([pq.read_table(f) for f in files], promote_options="default")
        keys = [("run_id", "ascending")] + ([("joint", "ascending")] if part == "joints" else [])
        return table.sort_by(keys).replace_schema_metadata(None)
