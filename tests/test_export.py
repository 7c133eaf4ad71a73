"""Trace.to_dataframe and `dftc export RUN_DIR --format csv|parquet|mat`: each file reads back to the
same numbers (pandas, pyarrow, scipy.io); bad input is one line and exit 2."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
import scipy.io

import dftc
from dftc.io.trace import SIGNALS, Trace

from conftest import run_cli


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A short run of configuration A with its fault, written by dftc run."""
    base = tmp_path_factory.mktemp("export")
    sc = dftc.load("paper_config_a").replace({"simulation.duration": 0.3, "faults[0].onset": 0.1,
                                              "simulation.record_every": 5, "name": "exported"})
    res = run_cli(["run", sc.save(base / "s.toml"), "--out", base / "out", "--no-figures", "--quiet"])
    assert res.code == 0, res.err
    return base / "out" / "exported", sc


def _same(a, b) -> bool:
    return np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float), equal_nan=True)


def test_to_dataframe_has_a_time_index_and_a_column_per_signal_and_joint(run_dir):
    tr = Trace.load(run_dir[0] / "trace.npz")
    df = tr.to_dataframe()
    assert df.index.name == "t" and _same(df.index, tr.t) and len(df) == len(tr.t) == 600
    assert list(df.columns) == [f"{s}[{j}]" for s in SIGNALS for j in (1, 2)]
    assert _same(df["q[2]"], tr.q[:, 1]) and _same(df["f_a_hat[1]"], tr.f_a_hat[:, 0])
    assert df["f_a[1]"].iloc[-1] == pytest.approx(8.0) and df["f_a[1]"].iloc[0] == 0.0


def _export(run_dir, fmt, *more):
    res = run_cli(["export", run_dir, "--format", fmt, *more])
    assert res.code == 0, res.err
    return res.out.strip().split(": ", 1)[1]


def test_csv_reads_back_the_same_numbers(run_dir, tmp_path):
    tr = Trace.load(run_dir[0] / "trace.npz")
    path = _export(run_dir[0], "csv", "--out", tmp_path / "run.csv")
    assert path == str(tmp_path / "run.csv")
    df = pd.read_csv(path, index_col="t", engine="python")        # python's float(): exact for 17 digits
    expected = tr.to_dataframe()
    assert list(df.columns) == list(expected.columns) and _same(df.index, tr.t)
    for col in expected.columns:
        assert _same(df[col], expected[col]), col
    assert df["tau_s[1]"].isna().all()          # no torque sensor: NaN, read back as NaN


def test_parquet_reads_back_the_same_numbers_and_the_run(run_dir):
    tr = Trace.load(run_dir[0] / "trace.npz")
    path = _export(run_dir[0], "parquet")
    assert path == str(run_dir[0] / "trace.parquet")
    table = pq.read_table(path)
    assert table.column_names == ["t", *tr.columns()]
    assert _same(table["t"].to_numpy(), tr.t)
    for name, values in tr.columns().items():
        assert _same(table[name].to_numpy(), values), name
    meta = json.loads(table.schema.metadata[b"dftc"])
    assert meta["metrics"] == json.loads((run_dir[0] / "metrics.json").read_text())
    assert meta["metadata"]["fault_onsets"] == [0.1] and meta["metadata"]["completed"] is True
    assert dftc.loads(meta["metadata"]["scenario_toml"]) == run_dir[1]


def test_mat_reads_back_the_same_numbers_and_the_run(run_dir):
    tr = Trace.load(run_dir[0] / "trace.npz")
    path = _export(run_dir[0], "mat")
    m = scipy.io.loadmat(path, simplify_cells=True)
    assert _same(m["t"], tr.t)
    for name in SIGNALS:
        assert m[name].shape == tr.signals[name].shape and _same(m[name], tr.signals[name]), name
    meta = m["metadata"]
    assert meta["scenario"] == "exported" and meta["dt"] == tr.dt and meta["record_period"] == tr.record_period
    assert float(meta["fault_onsets"]) == 0.1 and dftc.loads(meta["scenario_toml"]) == run_dir[1]
    assert json.loads(m["metrics"]) == json.loads((run_dir[0] / "metrics.json").read_text())


@pytest.mark.parametrize("argv, message", [
    (["--format", "xls"], "argument --format: invalid choice: 'xls'"),
    (["--format", "csv", "--out", "{dir}/none/x.csv"], "--out: the folder of"),
    (["--format", "csv", "--out", "{dir}"], "is a folder; name the file"),
])
def test_bad_options_are_one_line_and_exit_2(run_dir, argv, message):
    argv = [a.replace("{dir}", str(run_dir[0])) for a in argv]
    res = run_cli(["export", run_dir[0], *argv])
    assert res.code == 2 and message in res.err and res.err.count("\n") == 1 and "Traceback" not in res.err


def test_a_missing_or_foreign_folder_is_one_line_and_exit_2(tmp_path):
    res = run_cli(["export", tmp_path / "nothing", "--format", "csv"])
    assert res.code == 2 and res.err.startswith("dftc: error: RUN_DIR: ") and "is not a folder" in res.err
    res = run_cli(["export", tmp_path, "--format", "parquet"])
    assert res.code == 2 and "has no trace.npz" in res.err and res.err.count("\n") == 1
    (tmp_path / "trace.npz").write_bytes(b"not a trace")
    res = run_cli(["export", tmp_path, "--format", "mat"])
    assert res.code == 2 and "cannot read its trace.npz" in res.err and res.err.count("\n") == 1
    (tmp_path / "trace.npz").write_bytes(b"PK\x03\x04" + b"\x00" * 64)     # a zip's magic, then nothing
    res = run_cli(["export", tmp_path, "--format", "csv"])
    assert res.code == 2 and "cannot read its trace.npz" in res.err and res.err.count("\n") == 1
