"""``dftc tune FILE --out DIR``: generations of trials, each a campaign run on Dask, then the held-out set.

Each generation's trials are asked together (study.py), written to DIR before any of their runs,
expanded into campaigns (the evaluation set with the trial's parameters in [set]) and their chunks
submitted together to the cluster, exactly as ``dftc campaign`` runs them (campaign/work.py). Each
chunk is written as it arrives; a trial's result is computed from its rows alone (objective.py) and
told in trial order once the whole generation is in. The held-out campaign then runs the best
trial (or the Pareto front) and the file's own gains, which are also run on the evaluation set.
"""
from __future__ import annotations

import time
from pathlib import Path

from dftc.components import registry
from dftc.studies.campaign import expand
from dftc.studies.campaign.execute import CampaignFailed, connect
from dftc.studies.campaign.progress import Progress
from dftc.studies.campaign.store import Store
from dftc.studies.campaign.work import run_chunk
from dftc.studies.tune import objective, study as st
from dftc.studies.tune.store import TuneStore
from dftc.studies.tune.trials import result_of, trial_campaign

SYNCHRONOUS = "synchronous"      # scheduler: run every chunk in this process (tests, replay)


class TuneFailed(CampaignFailed):
    """A trial's chunk raised on its worker, or the study did not replay."""


class Evaluator:
    """Runs jobs (label, campaign, folder) on one cluster, started at the first job that needs it."""

    def __init__(self, scheduler=None, workers=None, progress=None):
        self.scheduler, self.workers, self.progress = scheduler, workers, progress
        self.client = self.cluster = None

    def close(self) -> None:
        if self.client is not None and self.client is not self.scheduler:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def run(self, jobs: list[tuple], on_done) -> None:
        """Simulate what is missing of each job; ``on_done(label, campaign, store)`` once a job's
        chunks are all written, in the order they complete."""
        pending, work, total, done_runs = {}, [], 0, 0
        for label, c, folder in jobs:
            rows = expand.runs(c)
            chunks = expand.chunks(c, rows)
            store = Store(folder)
            store.open(c, None, chunks, restart=True)
            digest = c.digest()
            done = store.done(digest, chunks)
            todo = [k for k in range(len(chunks)) if k not in done]
            total += len(rows)
            done_runs += sum(len(chunks[k]) for k in done)
            pending[label] = [c, store, set(todo), digest]
            work += [(label, c, k, [(r, rows[r]) for r in chunks[k]]) for k in todo]
        for label, (c, store, todo, _) in list(pending.items()):
            if not todo:
                on_done(label, c, store)
        bar = Progress(total, done_runs, enabled=self.progress)
        failures = []
        try:
            for label, k, result, error in self._results(work):
                c, store, todo, digest = pending[label]
                if error is not None:
                    failures.append(f"{label} chunk {k}: {error}")
                    continue
                store.write_chunk(result, digest)
                bar.advance(len(result["runs"]))
                todo.discard(k)
                if not todo:
                    on_done(label, c, store)
        finally:
            bar.close()
        if failures:
            raise TuneFailed(f"{len(failures)} chunks failed ({failures[0]}); the others are written, rerun the "
                             "same command to retry")

    def _results(self, work):
        components = registry.portable()
        if self.scheduler == SYNCHRONOUS:
            for label, c, k, runs in work:
                yield label, k, run_chunk(c, k, runs, frozenset(), components), None
            return
        if not work:
            return
        if self.client is None:
            self.client, self.cluster = connect(self.scheduler, self.workers)
        from distributed import as_completed
        futures, keys, digests = [], {}, {}
        for label, c, k, runs in work:
            if label not in digests:
                digests[label] = c.digest()
            f = self.client.submit(run_chunk, c, k, runs, frozenset(), components, pure=False,
                                   key=f"dftc-tune-{digests[label][:16]}-chunk-{k}")
            futures.append(f)
            keys[f.key] = (label, k)
        for fut in as_completed(futures):
            label, k = keys[fut.key]
            if fut.status == "error":
                yield label, k, None, fut.exception()
            else:
                yield label, k, fut.result(), None
            fut.release()


def run_tune(tune, out, source_text: str | None = None, scheduler=None, workers: int | None = None,
             restart: bool = False, progress: bool | None = None, log=None) -> dict:
    """Run what is missing of ``tune`` in ``out``; write the outputs (report.py). Returns the report's
    summary with "wall_s", "evaluated" (trials run now) and "resumed" (trials found done)."""
    from dftc.studies.tune.report import write_outputs
    t0 = time.perf_counter()
    from dftc.engine.probe import check_registered
    check_registered()           # a user step that does not compile stops here, not in the workers
    if source_text is None and Path(tune.source).is_file():
        source_text = Path(tune.source).read_text(encoding="utf-8")
    store = TuneStore(out)
    store.open(tune, source_text, restart)
    study = st.new_study(tune)
    ev = Evaluator(scheduler, workers, progress)
    results, evaluated, resumed = [], 0, 0
    try:
        for g in range(tune.generations()):
            asked = st.ask(study, tune, g)
            proposals = [{"number": t.number, "params": {p.path: t.params[p.path] for p in tune.params}}
                         for t in asked]
            on_disk = store.generation(g)
            if on_disk is None:
                store.write_generation(g, st.generation_seed(tune.seed, g), proposals)
            elif on_disk != proposals:
                raise TuneFailed(f"generation {g}: the sampler proposes other trials than the ones in {out} (another "
                                 "dftc or Optuna version?); use --restart to start over")
            got = {p["number"]: store.result(p["number"]) for p in proposals}
            missing = [p for p in proposals if got[p["number"]] is None]
            resumed += len(proposals) - len(missing)

            def finish(label, c, s, params_of={p["number"]: p["params"] for p in proposals}):
                got[label] = result_of(tune, c, s, label, params_of[label])
                store.write_result(label, got[label])

            ev.run([(p["number"], trial_campaign(tune.campaign, p["number"], p["params"]),
                     store.trial_dir(p["number"])) for p in missing], finish)
            evaluated += len(missing)
            for t in asked:
                st.tell(study, tune, t, got[t.number])
                results.append(got[t.number])
            if log and missing:
                b = objective.best(results)
                log(f"{tune.name}: generation {g + 1} of {tune.generations()}: {len(results)} trials; best "
                    + (f"{b['objective']:.4g} (trial {b['number']})" if b else "none feasible yet"))
        summary = write_outputs(tune, store, study, results, ev, log, wall=time.perf_counter() - t0)
    finally:
        ev.close()
    return {**summary, "wall_s": time.perf_counter() - t0, "evaluated": evaluated, "resumed": resumed}
