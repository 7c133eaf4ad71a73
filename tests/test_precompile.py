"""The cache compiled at install (dftc precompile, which make runs) seeds each new cache."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from dftc import _cache
from dftc.cli_precompile import DONE


def test_a_new_cache_is_seeded_with_the_functions_it_lacks_and_keeps_its_own(tmp_path, monkeypatch):
    installed = tmp_path / "installed" / "abc"
    files = {"engine_x/loop.run-10.py311.nbi": "index", "engine_x/loop.run-10.py311.1.nbc": "data",
             "robot_y/aba.fd-5.py311.nbi": "theirs", "robot_y/aba.fd-5.py311.1.nbc": "their data",
             "robot_y/rnea.g-7.py311.nbi": "g index", "robot_y/notes.txt": "not numba's"}
    for name, text in files.items():
        (installed / name).parent.mkdir(parents=True, exist_ok=True)
        (installed / name).write_text(text)
    user = tmp_path / "user" / "abc"
    (user / "robot_y").mkdir(parents=True)
    (user / "robot_y" / "aba.fd-5.py311.nbi").write_text("mine")          # its own index, no data yet
    monkeypatch.setenv("DFTC_PRECOMPILED", str(tmp_path / "installed"))
    _cache._seed(user, "abc")
    got = {str(p.relative_to(user)): p.read_text() for p in user.rglob("*") if p.is_file()}
    assert got == {"engine_x/loop.run-10.py311.nbi": "index", "engine_x/loop.run-10.py311.1.nbc": "data",
                   "robot_y/aba.fd-5.py311.nbi": "mine",                    # kept, and not given other data
                   "robot_y/rnea.g-7.py311.nbi": "g index"}                # a function it lacked
    other = tmp_path / "user" / "def"
    _cache._seed(other, "def")                                               # other sources: nothing
    assert not other.exists()
    monkeypatch.setenv("DFTC_PRECOMPILED", "none")
    fresh = tmp_path / "fresh" / "abc"
    _cache._seed(fresh, "abc")
    assert not fresh.exists()


_PROBE = """
import json
from dftc.io import scenario
from dftc.engine import sim
from dftc.engine.generate import loops
sim.simulate(scenario.shipped("paper_config_a").replace({"simulation.duration": 0.002, "faults": []}))
st = loops().run_loop.stats
print(json.dumps({"hits": sum(st.cache_hits.values()), "misses": sum(st.cache_misses.values())}))
"""


def _installed() -> bool:
    into = _cache.installed_dir()
    return into is not None and (into / _cache.source_hash() / DONE).exists()


@pytest.mark.skipif(not _installed(),
                    reason="no installed cache for these sources: `make test` compiles it first (dftc precompile)")
def test_a_first_run_in_an_empty_cache_loads_the_loop_compiled_at_install(tmp_path):
    env = dict(os.environ, DFTC_CACHE_DIR=str(tmp_path / "empty"))
    env.pop("DFTC_PRECOMPILED", None)
    out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.splitlines()[-1]) == {"hits": 1, "misses": 0}
    assert "compiling the engine" not in out.stderr


def test_precompile_into_a_folder_it_cannot_write_is_one_line(tmp_path, monkeypatch, capsys):
    from dftc.cli import main
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("DFTC_PRECOMPILED", str(blocker / "cache"))
    assert main(["precompile"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("dftc: error: precompile: cannot write the installed cache")


def test_precompile_with_no_installed_cache_is_one_line(monkeypatch, capsys):
    from dftc.cli import main
    monkeypatch.setenv("DFTC_PRECOMPILED", "none")
    assert main(["precompile"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ['dftc: error: precompile: DFTC_PRECOMPILED is "none" (no installed cache); unset it or name a folder']
