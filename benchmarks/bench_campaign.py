"""A campaign on Dask against the compiled batch on the same runs, in one process (``make bench``).

The bench campaign (BENCH below: configuration A under the realistic preset, 3 s runs) is run

* as one ``batch.simulate_many`` call on 2 threads over exactly the scenarios the campaign
  simulates (every judged run and every calibration run of every chunk): the reference;
* with ``run_campaign`` on a LocalCluster of 2 worker processes (1 thread each), already started
  and with the engine loaded, so that the time is the campaign's own: building, scheduling,
  simulating, measuring, writing the parts;
* the same on 1 worker, and the campaign at twice its size on 2 workers (how the cost grows).

Throughput is scenario-steps (plant steps of all runs simulated) per second of wall time; the
goal is campaign / reference >= 0.85. The per-run overhead is the campaign's wall time minus the
reference's, over the judged runs; the worker's share (a task's time outside simulate_many:
building the scenarios, measuring the runs, the Arrow tables) and the client's (writing the parts)
are measured apart.
"""
from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

BENCH = """\
name = "bench"
bases = ["paper_config_a"]
chunk_size = 30

[set]
"simulation.duration" = 3.0
"simulation.control_period" = 1e-3
"controller.k2" = 20.0
"controller.mu" = 20.0
"controller.rho2" = 2.0
"controller.eta_g" = 0.0

[axes]
controller = ["dftc", "dftc_nocomp", "smc"]
regime = ["practical"]
observer = ["torque_sensor"]
preset = ["realistic"]
seed = { from = 1, to = SEEDS }
fault_kind = ["bias", "loss_of_effectiveness", "stuck"]
fault_magnitude = { bias = [4.0, 16.0, 64.0], loss_of_effectiveness = [0.5] }
fault_onset = [1.5]
"""
SEEDS = 8


def _campaign(seeds: int):
    from dftc.studies.campaign.spec import from_dict
    import tomllib
    text = BENCH.replace("SEEDS", str(seeds))
    return from_dict(tomllib.loads(text)), text


def _all_scenarios(c):
    """Every scenario the campaign simulates, chunk by chunk: the calibration runs, then the runs."""
    from dftc.studies.campaign import expand
    from dftc.studies.reproduce import fault_free_runs
    from dftc.studies.robustness import run_key
    rows = expand.runs(c)
    out = []
    for chunk in expand.chunks(c, rows):
        scs = [expand.scenario_of(c, rows[r], r) for r in chunk]
        cal = {}
        for sc in scs:
            for x in fault_free_runs(sc):
                cal.setdefault(run_key(x), x)
        out += [*cal.values(), *scs]
    return out


def _timed_campaign(c, text, client) -> dict:
    from dftc.studies.campaign.execute import run_campaign
    import pyarrow.compute as pc
    import pyarrow.parquet as pq
    out = Path(tempfile.mkdtemp(prefix="dftc-bench-campaign-"))
    try:
        res = run_campaign(c, out, text, scheduler=client, progress=False)
        timing = pq.read_table(out / "timing")
        steps = pc.sum(timing["steps"]).as_py() + pc.sum(timing["calibration_steps"]).as_py()
        sim = pc.sum(timing["wall_time_s"]).as_py()
        chunk_wall = sum({r["chunk"]: r["chunk_wall_s"] for r in timing.to_pylist()}.values())
        chunk_sim = pc.sum(timing["chunk_simulate_s"]).as_py()
        return {"wall_s": res["chunks_wall_s"], "write_s": res["write_s"], "steps": steps, "runs": res["runs"],
                "chunks": res["chunks"], "worker_busy_s": chunk_wall, "worker_simulate_s": chunk_sim,
                "worker_judged_sim_s": sim}
    finally:
        shutil.rmtree(out, ignore_errors=True)


def _warm(client) -> None:
    """Load the engine on every worker (a short campaign chunk)."""
    from dftc.studies.campaign import expand
    from dftc.studies.campaign.work import run_chunk
    c, _ = _campaign(1)
    rows = expand.runs(c)
    client.run(lambda: run_chunk(c, 0, [(0, rows[0])]) and None)


def campaign_bench() -> dict:
    import numba
    from distributed import Client, LocalCluster
    from dftc.engine.batch import simulate_many
    c, text = _campaign(SEEDS)
    scenarios = _all_scenarios(c)
    simulate_many(scenarios[:1], 2)
    t0 = time.perf_counter()
    traces = simulate_many(scenarios, 2)
    ref_wall = time.perf_counter() - t0
    ref_steps = sum(t.steps for t in traces)
    del traces
    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                           silence_logs=50)
    client = Client(cluster)
    start_s = time.perf_counter() - t0
    try:
        _warm(client)
        two = _timed_campaign(c, text, client)
        c2, text2 = _campaign(2 * SEEDS)
        double = _timed_campaign(c2, text2, client)
        cluster.scale(1)
        client.wait_for_workers(1)
        while len(client.scheduler_info()["workers"]) > 1:
            time.sleep(0.1)
        one = _timed_campaign(c, text, client)
    finally:
        client.close()
        cluster.close()
    ref_rate = ref_steps / ref_wall
    judged = two["runs"]
    per_run = {
        "total_ms": 1e3 * (two["wall_s"] - ref_wall * two["steps"] / ref_steps) / judged,
        "worker_ms": 1e3 * (two["worker_busy_s"] - two["worker_simulate_s"]) / judged,
        "client_write_ms": 1e3 * two["write_s"] / judged,
    }
    growth_b = (double["wall_s"] - two["wall_s"]) / (double["runs"] - two["runs"])
    return {
        "campaign_runs": judged, "campaign_chunks": two["chunks"], "campaign_scenarios_simulated": len(scenarios),
        "campaign_plant_steps": two["steps"], "campaign_reference_steps": ref_steps,
        "campaign_reference_wall_s": ref_wall, "campaign_reference_steps_per_s": ref_rate,
        "campaign_wall_s_2workers": two["wall_s"], "campaign_steps_per_s_2workers": two["steps"] / two["wall_s"],
        "campaign_over_simulate_many": (two["steps"] / two["wall_s"]) / ref_rate,
        "campaign_wall_s_1worker": one["wall_s"], "campaign_2workers_speedup": one["wall_s"] / two["wall_s"],
        "campaign_runs_double": double["runs"], "campaign_wall_s_double": double["wall_s"],
        "campaign_s_per_run_marginal_2workers": growth_b,
        "campaign_s_fixed_2workers": two["wall_s"] - growth_b * judged,
        "campaign_overhead_ms_per_run": per_run, "campaign_cluster_start_s": start_s,
        "campaign_numba_threads": numba.config.NUMBA_NUM_THREADS,
    }


if __name__ == "__main__":
    import json
    print(json.dumps(campaign_bench(), indent=1))
