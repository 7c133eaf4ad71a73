"""Campaigns on real Dask processes: a scheduler and workers started as separate processes, a worker
killed mid-campaign, a client killed and resumed, 1 and 2 workers, a replay. Every run appears
exactly once and the dataset is the same byte for byte whatever happened on the way."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from dftc.studies.campaign import expand, spec
from dftc.studies.campaign.execute import run_campaign
from dftc.studies.campaign.store import Store, part_name
from dftc.cli import main

BIN = Path(sys.executable).parent
CAMPAIGN = """\
name = "proc"
bases = ["paper_config_a"]
chunk_size = 3

[set]
"simulation.duration" = 1.4
"simulation.control_period" = 1e-3
"controller.k2" = 20.0
"controller.mu" = 20.0
"controller.rho2" = 2.0
"controller.eta_g" = 0.0

[axes]
controller = ["dftc", "pid"]
regime = ["practical"]
observer = ["torque_sensor"]
preset = ["realistic"]
seed = { from = 1, to = 2 }
fault_kind = ["none", "bias", "stuck"]
fault_magnitude = { bias = [5.0, 40.0] }
fault_onset = [1.0]

[recovery]
time = 0.2
tolerance = 0.05
"""


def parts(d: Path, part: str = "runs") -> dict[str, bytes]:
    return {f.name: f.read_bytes() for f in sorted((d / part).glob("part-*.parquet"))}


def run_ids(d: Path) -> list[int]:
    return sorted(pq.read_table(d / "runs", columns=["run_id"]).column(0).to_pylist())


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    d = tmp_path_factory.mktemp("campaign")
    f = d / "proc.toml"
    f.write_text(CAMPAIGN)
    c = spec.load(f)
    from dftc.studies.campaign.work import run_chunk
    rows = expand.runs(c)
    run_chunk(c, 0, [(0, rows[0])])
    return f, c


@pytest.fixture(scope="module")
def reference(campaign, tmp_path_factory):
    """The campaign on an embedded LocalCluster of one worker."""
    f, c = campaign
    out = tmp_path_factory.mktemp("ref")
    res = run_campaign(c, out, f.read_text(), workers=1, progress=False)
    assert (res["ran"], res["resumed"]) == (res["chunks"], 0)
    return out


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """``dask scheduler`` and two ``dask worker`` processes (no nanny: a killed worker stays dead)."""
    d = tmp_path_factory.mktemp("cluster")
    sched_file = d / "scheduler.json"
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    procs = [subprocess.Popen([str(BIN / "dask"), "scheduler", "--scheduler-file", str(sched_file), "--port", "0",
                               "--no-dashboard"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    deadline = time.monotonic() + 60
    while not sched_file.exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    address = json.loads(sched_file.read_text())["address"]
    workers = [subprocess.Popen([str(BIN / "dask"), "worker", address, "--nthreads", "1", "--no-nanny",
                                 "--no-dashboard"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
               for _ in range(2)]
    from distributed import Client
    with Client(address, timeout=60) as client:
        client.wait_for_workers(2, timeout=60)
    yield address, workers
    for p in [*workers, *procs]:
        p.kill()
        p.wait()


def test_reference_has_every_run_once_and_the_expected_outcomes(campaign, reference):
    f, c = campaign
    runs = pq.read_table(reference / "runs").to_pylist()
    assert [r["run_id"] for r in runs] == list(range(expand.count(c))) == list(range(28))
    joints = pq.read_table(reference / "joints")
    assert joints.num_rows == 2 * len(runs)
    # closed-loop outcomes: every run completes; dftc recovers the 5 N m bias on both joints in both seeds
    assert all(r["completed"] and r["calibrated"] for r in runs)
    bias5 = [r for r in runs if r["controller"] == "dftc" and r["fault_magnitude"] == 5.0]
    assert len(bias5) == 4 and all(r["recovered"] and r["detected"] and r["isolated_correctly"] for r in bias5)
    # a stuck actuator is detected on its own joint by every controller
    stuck = [r for r in runs if r["fault_kind"] == "stuck"]
    assert len(stuck) == 8 and all(r["detected"] and r["isolated_correctly"] for r in stuck)
    # the recovery outcome is the criterion of the file: within 0.05 rad from onset + 0.2 s on
    assert all(r["recovered"] == (r["recovery_error"] <= 0.05) for r in runs)
    assert all(r["recovery_from"] == 1.2 for r in runs)
    assert 0 < sum(r["recovered"] for r in runs) < len(runs)
    summary = json.loads((reference / "summary.json").read_text())
    assert summary["overall"]["recovery"]["successes"] == sum(r["recovered"] for r in runs)
    assert (reference / "report.md").read_text().startswith("# Campaign proc")
    assert list((reference / "figures").glob("recovery_*.png"))


def test_scheduler_and_two_worker_processes_give_the_same_dataset(campaign, reference, cluster, tmp_path):
    f, _ = campaign
    address, _ = cluster
    out = tmp_path / "two"
    done = subprocess.run([str(BIN / "dftc"), "campaign", str(f), "--out", str(out), "--scheduler", address,
                           "--keep-traces", "3,5"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "\r[" not in done.stderr             # no progress bar without a terminal
    kept = sorted(p.name for p in (out / "traces").iterdir())
    assert kept == ["proc__run3", "proc__run5"]
    metrics = json.loads((out / "traces" / "proc__run3" / "metrics.json").read_text())
    assert metrics["detection"]["calibration_runs"] == 5 and (out / "traces" / "proc__run3" / "trace.npz").exists()
    for part in ("runs", "joints"):
        assert parts(out, part) == parts(reference, part)
    workers = {r["worker"] for r in pq.read_table(out / "timing").to_pylist()}
    assert len(workers) == 2                    # both workers ran chunks


def test_a_worker_killed_mid_campaign_loses_nothing(campaign, reference, cluster, tmp_path):
    f, c = campaign
    address, workers = cluster
    killed = []

    def kill_one(done, total):
        if not killed:
            workers[0].send_signal(signal.SIGKILL)
            workers[0].wait()
            killed.append(done)

    out = tmp_path / "killed_worker"
    res = run_campaign(c, out, f.read_text(), scheduler=address, progress=False, on_chunk=kill_one)
    assert killed and killed[0] < res["runs"]       # it died while chunks were still to run
    assert run_ids(out) == list(range(res["runs"]))
    for part in ("runs", "joints"):
        assert parts(out, part) == parts(reference, part)


def test_a_killed_client_resumes_and_runs_only_what_is_missing(campaign, reference, cluster, tmp_path):
    f, c = campaign
    out = tmp_path / "killed_client"
    total = len(expand.chunks(c, expand.runs(c)))
    address, _ = cluster
    proc = subprocess.Popen([str(BIN / "dftc"), "campaign", str(f), "--out", str(out), "--scheduler", address,
                             "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None and len(list((out / "runs").glob("part-*"))) < 2:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)          # the client, mid-campaign
    proc.wait()
    before = sorted((out / "runs").glob("part-*.parquet"))
    assert 2 <= len(before) < total
    # what an interruption can leave: a stray temporary, a torn part, a part without its runs part
    missing = [k for k in range(total) if not (out / "runs" / part_name(k)).exists()]
    (out / "runs" / ".part-000099.x.parquet").write_bytes(b"half")
    (out / "runs" / part_name(missing[0])).write_bytes(b"PAR1 torn")
    (out / "joints" / part_name(missing[1])).write_bytes((reference / "joints" / part_name(missing[1])).read_bytes())
    kept = {p.name: p.stat().st_mtime_ns for p in before}
    assert main(["campaign", str(f), "--out", str(out), "--scheduler", address, "--quiet"]) == 0
    assert {p.name: p.stat().st_mtime_ns for p in before} == kept     # finished chunks were not run again
    assert run_ids(out) == list(range(expand.count(c)))
    assert not list((out / "runs").glob(".part-*"))
    for part in ("runs", "joints"):
        assert parts(out, part) == parts(reference, part)


def test_a_changed_campaign_is_refused_unless_restarted(campaign, reference, tmp_path, capsys):
    f, _ = campaign
    changed = tmp_path / "changed.toml"
    changed.write_text(f.read_text().replace("tolerance = 0.05", "tolerance = 0.1"))
    out = tmp_path / "copy"
    Store(out).dir.mkdir()
    for name in ("campaign.json", "campaign.toml"):
        (out / name).write_bytes((reference / name).read_bytes())
    assert main(["campaign", str(changed), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--out:" in err and "differs from this file" in err and "--restart" in err and err.count("\n") == 1


def test_replay_reproduces_a_row_bit_for_bit(campaign, reference, capsys):
    _, c = campaign
    runs = pq.read_table(reference / "runs").to_pylist()
    rid = next(r["run_id"] for r in runs if r["fault_kind"] == "bias" and r["controller"] == "dftc")
    assert main(["campaign", "replay", str(reference), str(rid)]) == 0
    assert "reproduced bit for bit" in capsys.readouterr().out
    name = expand.run_name(c, rid)
    metrics = json.loads((reference / "replay" / name / "metrics.json").read_text())
    row = next(r for r in runs if r["run_id"] == rid)
    assert metrics["detection"]["isolated_joint"] == row["isolated_joint"]
    # every per-joint metric of metrics.json (written by outputs.write_run) is in the joints rows, equal
    joints = pq.read_table(reference / "joints", filters=[("run_id", "=", rid)]).sort_by("joint").to_pylist()
    assert len(joints) == len(metrics["joints"]) == 2
    for jm, jr, det in zip(metrics["joints"], joints, metrics["detection"]["joints"]):
        for key, value in jm.items():
            assert jr["joint_fault_onset" if key == "fault_onset" else key] == value, key
        assert (jr["threshold"], jr["first_alarm"], jr["joint_detection_delay"]) == \
            (det["threshold"], det["first_alarm"], det["detection_delay"])
    assert (reference / "replay" / name / "trace.npz").exists()
    # a row that was altered is caught
    store_file = reference / "runs" / part_name(row["chunk"])
    table = pq.read_table(store_file)
    import pyarrow as pa
    import pyarrow.compute as pc
    col = table.column("recovery_error")
    bumped = pc.if_else(pc.equal(table.column("run_id"), rid), pc.add(col, 1e-12), col)
    saved = store_file.read_bytes()
    try:
        pq.write_table(table.set_column(table.schema.get_field_index("recovery_error"), "recovery_error", bumped)
                       .replace_schema_metadata(table.schema.metadata), store_file)
        assert main(["campaign", "replay", str(reference), str(rid), "--no-figures"]) == 1
        assert "runs.recovery_error" in capsys.readouterr().err
    finally:
        store_file.write_bytes(saved)
    assert pa is not None
