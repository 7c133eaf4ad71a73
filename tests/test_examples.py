"""The tutorial runs as written, and the API reference builds from the docstrings without a warning."""
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_tutorial_runs_and_says_what_it_measured(tmp_path):
    r = subprocess.run([sys.executable, str(ROOT / "examples" / "tutorial.py"), str(tmp_path)], capture_output=True,
                       text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    lines = r.stdout.splitlines()
    assert lines[0] == "paper_config_a: 2 joints, controller dftc, observer local"
    assert "completed: True" in lines[1]
    rmse = {line.split(":")[0]: float(line.split("after the fault ")[1].split()[0])
            for line in lines if "worst tracking RMSE after the fault" in line}
    assert set(rmse) == {"paper_config_a", "super_twisting"}
    assert rmse["super_twisting"] < rmse["paper_config_a"] < 1e-3      # measured 1.0e-5 and 1.1e-4 rad
    assert sorted(p.name for p in (tmp_path / "paper_config_a").iterdir()) == [
        "errors_torque.png", "fault_estimate.png", "tracking.png"]


def test_the_api_reference_builds_without_a_warning(tmp_path):
    r = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
                        str(ROOT / "docs" / "site"), str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    api = (tmp_path / "api.html").read_text()
    for name in ("dftc.api.load", "dftc.api.simulate", "dftc.components.declare.Component",
                 "dftc.components.registry.register", "dftc.io.scenario.Scenario.replace"):
        assert f'id="{name}"' in api, name
