"""The command line, in-process through ``dftc.cli.main`` (plus one real subprocess)."""
from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import tomllib

import numpy as np
import pytest

from dftc import cli

from helpers import run_main, shortened, to_toml
from dftc.io.scenario import load, shipped

JOINT_KEYS = {"joint", "faulty", "fault_onset", "tracking_rmse_pre", "tracking_rmse_post",
              "tracking_max_post", "fault_estimate_rmse", "fault_estimate_nrmse",
              "fault_settling_time", "coupling_rms", "torque_rms", "torque_tv"}
TOP_KEYS = {"scenario", "dt", "duration", "wall_time_s", "steps_per_second", "joints", "completed"}
TRACE_ARRAYS = ("q", "q_d", "dq", "u", "f_a", "f_a_hat")


# ----------------------------------------------------------------------------- helpers

def write_scenario(path, raw: dict):
    path.write_text(to_toml(raw), encoding="utf-8")
    return path


def raw_a() -> dict:
    return shipped("paper_config_a").to_dict()


def assert_one_error_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def test_toml_helper_round_trips(tmp_path):
    raw = raw_a()
    assert tomllib.loads(to_toml(raw)) == raw


# ----------------------------------------------------------------------------- validate

@pytest.mark.parametrize("name, joints", [("paper_config_a", 2), ("paper_config_b", 4)])
def test_validate_shipped(name, joints, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the name is looked up in the package, not the working folder
    code, out, err = run_main(["validate", name], capsys)
    assert code == 0, err
    assert err == ""
    assert out.strip() == f"{name}: valid ({joints} joints, 1 faults)"


def test_validate_file(tmp_path, capsys):
    raw = raw_a()
    raw["name"] = "my_arm"
    raw["faults"].append({"joint": 2, "onset": 1.0, "expression": "sin(t)"})
    p = write_scenario(tmp_path / "mine.toml", raw)
    code, out, err = run_main(["validate", p], capsys)
    assert code == 0, err
    assert out.strip() == "my_arm: valid (2 joints, 2 faults)"


def _unknown_key(raw):
    raw["observer"]["kappa9"] = 1.0


def _bad_expression(raw):
    raw["faults"][0]["expression"] = "__import__('os').system('true')"


def _out_of_range(raw):
    raw["simulation"]["dt"] = 0.5


def _bad_joint(raw):
    raw["faults"][0]["joint"] = 3


BAD_FILES = [
    ("unknown-key", _unknown_key, "observer.kappa9"),
    ("bad-expression", _bad_expression, "faults[0].expression"),
    ("out-of-range", _out_of_range, "simulation.dt"),
    ("fault-joint", _bad_joint, "faults[0].joint"),
]


@pytest.mark.parametrize("command", ["validate", "run"])
@pytest.mark.parametrize("mutate, field", [b[1:] for b in BAD_FILES], ids=[b[0] for b in BAD_FILES])
def test_bad_scenario_file(command, mutate, field, tmp_path, capsys):
    raw = raw_a()
    mutate(raw)
    p = write_scenario(tmp_path / "bad.toml", raw)
    code, out, err = run_main([command, p] + (["--out", tmp_path / "out", "--no-figures"] if command == "run" else []),
                              capsys)
    assert code == 2
    line = assert_one_error_line(err)
    assert line.startswith("dftc: error:")
    assert field in line
    assert out == ""
    assert not (tmp_path / "out").exists()


def test_invalid_toml(tmp_path, capsys):
    p = tmp_path / "broken.toml"
    p.write_text('name = "x"\n[robot\nmodel = 3\n', encoding="utf-8")
    code, _, err = run_main(["validate", p], capsys)
    assert code == 2
    line = assert_one_error_line(err)
    assert line.startswith("dftc: error:") and "broken.toml" in line and "TOML" in line


def test_binary_file(tmp_path, capsys):
    p = tmp_path / "picture.toml"
    p.write_bytes(bytes(range(128, 256)))
    code, _, err = run_main(["validate", p], capsys)
    assert code == 2
    assert assert_one_error_line(err).startswith("dftc: error:")


def test_missing_file(tmp_path, capsys):
    code, _, err = run_main(["validate", tmp_path / "absent.toml"], capsys)
    assert code == 2
    line = assert_one_error_line(err)
    assert line.startswith("dftc: error:") and "absent.toml" in line


@pytest.mark.parametrize("argv, needle", [
    ([], "required"),
    (["frobnicate"], "frobnicate"),
    (["validate"], "scenario"),
    (["run"], "scenario"),
    (["run", "paper_config_a", "--colour"], "--colour"),
])
def test_bad_arguments(argv, needle, capsys):
    code, out, err = run_main(argv, capsys)
    assert code == 2
    line = assert_one_error_line(err)
    assert line.startswith("dftc") and "error:" in line and needle in line
    assert out == ""


def test_subprocess_exit_code(tmp_path):
    raw = raw_a()
    raw["controller"]["mu"] = -1.0
    p = write_scenario(tmp_path / "bad.toml", raw)
    bad = subprocess.run([sys.executable, "-m", "dftc", "validate", str(p)],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2
    assert "Traceback" not in bad.stderr
    assert bad.stderr.splitlines() == [bad.stderr.strip()]
    assert bad.stderr.startswith("dftc: error: controller.mu:")
    assert bad.stdout == ""


# ----------------------------------------------------------------------------- help

@pytest.mark.parametrize("argv, needles", [
    (["--help"], ["fault-tolerant", "run", "reproduce", "validate"]),
    (["run", "--help"], ["scenario", "metrics.json", "trace.npz", "--no-figures", "--out"]),
    (["reproduce", "--help"], ["paper_config_a", "paper_config_b", "report.md", "--no-step-check"]),
    (["validate", "--help"], ["validate", "first problem"]),
])
def test_help(argv, needles, capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(argv)
    assert info.value.code in (0, None)
    out, err = capsys.readouterr()
    assert err == ""
    text = " ".join(out.split())  # argparse wraps lines
    for needle in needles:
        assert needle in text, needle


# ----------------------------------------------------------------------------- run

def _check_trace(z, n_samples: int, n_joints: int):
    assert z["t"].shape == (n_samples,)
    for key in TRACE_ARRAYS:
        assert z[key].shape == (n_samples, n_joints), key
        assert np.all(np.isfinite(z[key])), key


def _check_joint_keys(metrics: dict, n_joints: int):
    assert TOP_KEYS <= set(metrics)
    assert [j["joint"] for j in metrics["joints"]] == list(range(1, n_joints + 1))
    for j in metrics["joints"]:
        assert set(j) == JOINT_KEYS


def test_run_short(tmp_path, capsys):
    raw = raw_a()
    raw["name"] = "short_a"
    raw["faults"][0]["onset"] = 0.2
    raw["simulation"].update(duration=0.5, record_every=5)
    p = write_scenario(tmp_path / "short.toml", raw)
    out_dir = tmp_path / "out"
    code, out, err = run_main(["run", p, "--out", out_dir, "--no-figures"], capsys)
    assert code == 0, err
    assert err == ""
    assert "short_a" in out and "0.5 s simulated" in out
    d = out_dir / "short_a"
    assert not list(d.glob("*.png"))

    text = (d / "metrics.json").read_text(encoding="utf-8")
    assert "NaN" not in text and "Infinity" not in text  # strict JSON: undefined metrics are null
    m = json.loads(text)
    _check_joint_keys(m, 2)
    assert m["scenario"] == "short_a"
    assert m["dt"] == 1e-4 and m["duration"] == 0.5
    assert m["completed"] is True
    assert m["simulated_time"] == pytest.approx(0.5)
    assert m["wall_time_s"] > 0 and m["steps_per_second"] > 0
    j1, j2 = m["joints"]
    assert j1["faulty"] is True and j1["fault_onset"] == 0.2
    assert j2["faulty"] is False and j2["fault_onset"] is None
    assert j2["fault_estimate_nrmse"] is None and j2["fault_settling_time"] is None
    # 0.5 s is shorter than the 1 s settling window: the windowed tracking metrics are undefined
    assert j1["tracking_rmse_pre"] is None and j1["tracking_rmse_post"] is None

    with np.load(d / "trace.npz") as z:
        _check_trace(z, 1000, 2)  # 0.5 s / 1e-4 s, every 5th sample
        t = z["t"]
        assert t[0] == 0.0 and np.allclose(np.diff(t), 5e-4)
        # the fault of the scenario file is what reached the actuator: 8 N m on joint 1 from 0.2 s
        f_a = z["f_a"]
        assert np.all(f_a[t < 0.2 - 1e-9, 0] == 0.0)
        assert np.all(f_a[t >= 0.2 - 1e-9, 0] == 8.0)
        assert np.all(f_a[:, 1] == 0.0)
        # the metrics are those of every control sample, which the recorded fifth comes close to
        u = z["u"]
        for i, j in enumerate(m["joints"]):
            assert j["torque_rms"] == pytest.approx(math.sqrt(np.mean(u[:, i] ** 2)), rel=1e-2)
            assert j["coupling_rms"] == pytest.approx(math.sqrt(np.mean(z["coupling"][:, i] ** 2)), rel=1e-2)
        # tracking: the run starts on the reference and stays close to it over 0.5 s
        assert np.max(np.abs(z["q_d"] - z["q"])) < 0.5
        assert bool(z["completed"]) is True
    # ... and trace.npz recomputes them (its tallies)
    from dftc.analysis.metrics import run_metrics
    from dftc.io.trace import Trace
    from dftc.studies.outputs import json_safe
    assert json_safe(run_metrics(Trace.load(d / "trace.npz")))["joints"] == m["joints"]


def _gut_controller(raw):
    """No feedback, no compensation, no model: the arm falls under gravity."""
    raw["controller"].update(k1=0.0, k2=0.0, rho1=1e-9, rho2=0.0, mu=0.0, eta_f=0.0, eta_g=0.0, eta_p=0.0,
                             compensate=False, nominal_model=False)
    raw["simulation"].update(divergence_limit=2.0, duration=3.0)
    raw["faults"] = []


def _huge_fault(raw):
    raw["faults"][0].update(expression="1e6", onset=0.1)
    raw["simulation"].update(duration=1.0)


@pytest.mark.parametrize("mutate", [_gut_controller, _huge_fault], ids=["falls", "huge-fault"])
def test_run_diverges(mutate, tmp_path, capsys):
    raw = raw_a()
    raw["name"] = "doomed"
    mutate(raw)
    duration = raw["simulation"]["duration"]
    p = write_scenario(tmp_path / "doomed.toml", raw)
    out_dir = tmp_path / "out"
    code, out, err = run_main(["run", p, "--out", out_dir, "--no-figures"], capsys)
    assert code == 1
    line = assert_one_error_line(err)
    found = re.search(r"diverged at t = ([0-9.eE+-]+) s on joint (\d+)", line)
    assert found, line
    t_div, joint = float(found.group(1)), int(found.group(2))
    assert 0.0 < t_div < duration
    assert joint == 1
    kept = int(re.search(r"keeps the (\d+) samples", line).group(1))

    m = json.loads((out_dir / "doomed" / "metrics.json").read_text(encoding="utf-8"))
    _check_joint_keys(m, 2)
    assert m["completed"] is False
    assert "diverged" in m["message"]
    assert m["simulated_time"] == pytest.approx(t_div, abs=1e-4)
    with np.load(out_dir / "doomed" / "trace.npz") as z:
        assert 0 < kept < duration / 1e-4
        _check_trace(z, kept, 2)
        assert bool(z["completed"]) is False
        assert z["t"][-1] < t_div
        assert np.allclose(np.diff(z["t"]), 1e-4)


def test_run_four_joints(tmp_path, capsys):
    """Config B, shortened: one trace column per joint."""
    sc = shortened(shipped("paper_config_b"), 0.05, onset=0.02)
    raw = sc.to_dict()
    p = write_scenario(tmp_path / "b.toml", raw)
    assert load(p).n_joints == 4
    code, out, err = run_main(["run", p, "--out", tmp_path / "out", "--no-figures"], capsys)
    assert code == 0, err
    with np.load(tmp_path / "out" / "paper_config_b" / "trace.npz") as z:
        _check_trace(z, 500, 4)


def test_run_reports_detection_from_its_fault_free_twin(tmp_path, capsys):
    """A run with faults also runs its fault-free twin (first) for the FDI thresholds."""
    raw = raw_a()
    raw["name"] = "sensed_a"
    raw["faults"][0]["onset"] = 1.2
    raw["observer"]["level"] = "torque_sensor"
    raw["simulation"].update(duration=1.5)
    p = write_scenario(tmp_path / "sensed.toml", raw)
    code, out, err = run_main(["run", p, "--out", tmp_path / "o", "--no-figures"], capsys)
    assert code == 0, err
    assert "its fault-free twin (detection thresholds) ran in" in out
    assert not (tmp_path / "o" / "sensed_a_nofault").exists()      # the twin only sets thresholds
    det = json.loads((tmp_path / "o" / "sensed_a" / "metrics.json").read_text())["detection"]
    assert det["isolated_joint"] == 1 and det["false_alarms"] == 0
    assert 0.0 <= det["joints"][0]["detection_delay"] <= 0.05
    assert det["joints"][1]["detection_delay"] is None
    assert det["thresholds"] == [raw.get("fdi", {}).get("floor", 0.1)] * 2   # sensor residual is ~0 fault-free
    code, out, err = run_main(["run", p, "--out", tmp_path / "n", "--no-figures", "--no-detection"], capsys)
    assert code == 0, err
    assert "detection" not in json.loads((tmp_path / "n" / "sensed_a" / "metrics.json").read_text())
