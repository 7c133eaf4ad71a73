"""``dftc campaign FILE --out DIR``: the chunks on Dask distributed, the parts in DIR, the summary.

By default an embedded ``distributed.LocalCluster`` (worker processes, one thread each) runs the
chunks; ``scheduler`` names an existing cluster instead. The client is the only writer: each
finished chunk is written atomically (store.py) as it arrives, so an interrupted campaign keeps
every chunk it finished and the same command runs only what is missing. A worker that dies
mid-task has its task run again elsewhere by the scheduler; the client writes each chunk once.
"""
from __future__ import annotations

import logging
import os
import time
from pathlib import Path

from dftc.io.schema import ScenarioError
from dftc.studies.campaign import expand
from dftc.studies.campaign.progress import Progress
from dftc.studies.campaign.spec import Campaign
from dftc.studies.campaign.store import Store
from dftc.components import registry
from dftc.studies.campaign.work import run_chunk


class CampaignFailed(RuntimeError):
    """A chunk raised on its worker; the chunks that finished are written."""


def default_workers() -> int:
    """One worker process per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:        # not Linux
        return max(1, os.cpu_count() or 1)


def connect(scheduler, workers: int | None):
    """(client, cluster): a LocalCluster of ``workers`` processes, or the cluster at ``scheduler``
    (cluster None; ``scheduler`` may also be a distributed.Client, used as it is). Raises ScenarioError
    naming --scheduler when it cannot be reached."""
    from distributed import Client, LocalCluster
    if isinstance(scheduler, Client):
        return scheduler, None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers or default_workers(), threads_per_worker=1, processes=True,
                               dashboard_address=":0", silence_logs=logging.ERROR)
        return Client(cluster), cluster
    try:
        return Client(scheduler, timeout=15), None
    except (OSError, TimeoutError, ValueError) as exc:
        raise ScenarioError(f"--scheduler: cannot reach a Dask scheduler at {scheduler!r} ({exc})") from None


def _write_traces(store: Store, result: dict) -> None:
    from dftc.studies.outputs import write_run
    for trace, calibration, settings in result["traces"].values():
        write_run(trace, store.dir / "traces", figures=False, fault_free=calibration, fdi_settings=settings)


def run_campaign(c: Campaign, out: str | Path, source_text: str | None = None, scheduler=None,
                 workers: int | None = None, restart: bool = False, keep: frozenset = frozenset(),
                 progress: bool | None = None, log=None, on_chunk=None, docs=None) -> dict:
    """Run what is missing of campaign ``c`` in ``out``; write the summary when every chunk is done.
    ``source_text``: the campaign file's text, copied to DIR/campaign.toml (default: read from c.source
    when it is a file).
    Returns {"runs", "chunks", "resumed" (chunks found done), "ran" (chunks run now), "wall_s" (all
    of it), "chunks_wall_s" (until the last chunk was written; 0 if none ran), "write_s" (writing
    parts), "summary"}. ``on_chunk(done, total)`` is called after each chunk is written."""
    t0 = time.perf_counter()
    from dftc.engine.probe import check_registered
    check_registered()           # a user step that does not compile stops here, not in the workers
    if source_text is None and Path(c.source).is_file():
        source_text = Path(c.source).read_text(encoding="utf-8")
    rows = expand.runs(c)
    chunks = expand.chunks(c, rows)
    store = Store(out)
    store.open(c, source_text, chunks, restart)
    digest = c.digest()
    done = store.done(digest, chunks)
    todo = [k for k in range(len(chunks)) if k not in done]
    bar = Progress(len(rows), sum(len(chunks[k]) for k in done), enabled=progress)
    if log and done:
        log(f"{c.name}: {len(done)} of {len(chunks)} chunks already done in {out}; running the other {len(todo)}")
    failures, write_s, chunks_wall = [], 0.0, 0.0
    if todo:
        client, cluster = connect(scheduler, workers)
        try:
            from distributed import as_completed
            components = registry.portable()      # the user components the scenarios may name
            futures = [client.submit(run_chunk, c, k, [(r, rows[r]) for r in chunks[k]],
                                     frozenset(r for r in chunks[k] if r in keep), components,
                                     key=f"dftc-campaign-{digest[:16]}-chunk-{k}", pure=False)
                       for k in todo]
            for fut in as_completed(futures):
                if fut.status == "error":
                    failures.append(f"chunk {fut.key.rsplit('-', 1)[-1]}: {fut.exception()}")
                    continue
                result = fut.result()
                w0 = time.perf_counter()
                _write_traces(store, result)
                store.write_chunk(result, digest)
                write_s += time.perf_counter() - w0
                bar.advance(len(chunks[result["chunk"]]))
                if on_chunk:
                    on_chunk(len(rows) - bar.left, len(rows))
                fut.release()
            chunks_wall = time.perf_counter() - t0
        finally:
            bar.close()
            if client is not scheduler:
                client.close()
            if cluster is not None:
                cluster.close()
    if failures:
        raise CampaignFailed(f"{len(failures)} chunks failed ({failures[0]}); the others are written, "
                             "rerun the same command to retry")
    summary = finish(c, store, docs)
    return {"runs": len(rows), "chunks": len(chunks), "resumed": len(done), "ran": len(todo),
            "wall_s": time.perf_counter() - t0, "chunks_wall_s": chunks_wall, "write_s": write_s,
            "summary": summary}


def finish(c: Campaign, store: Store, docs=None) -> dict:
    """DIR/summary.json, DIR/report.md and DIR/figures/ from the dataset alone (with ``docs``, also
    docs/CAMPAIGNS.md)."""
    from dftc.studies.campaign.report_files import write_summary
    return write_summary(c, store, docs)

