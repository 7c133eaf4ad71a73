"""What the long commands say while they work: reproduce's steps with the time left, precompile's
processes as each ends."""
from __future__ import annotations

import re
import subprocess
import sys

from dftc import cli_precompile
from dftc.studies import reproduce


def test_reproduce_progress_counts_steps_and_estimates_the_time_left(monkeypatch):
    clock = iter([100.0, 101.0, 104.0, 110.0])
    monkeypatch.setattr(reproduce.time, "perf_counter", lambda: next(clock))
    lines = []
    p = reproduce.Progress([1.0, 3.0, 2.0], lines.append)
    for what in ("twin", "run", "check"):
        p.step(what)
    assert lines[0] == "[1/3] twin (1.0 s; 1 s so far, about 5 s left)"       # 1 s for 1 of 6 units
    assert lines[1] == "[2/3] run (3.0 s; 4 s so far, about 2 s left)"        # 4 s for 4 of 6
    assert lines[2] == "[3/3] check (6.0 s; 10 s so far)"


def test_reproduce_weighs_its_steps_by_plant_steps_and_joints():
    """The paper arms (2 and 4 joints, 200 000 plant steps each): twin, run with figures, step check."""
    scs = [reproduce.shipped(n) for n in reproduce.PAPER]
    assert reproduce.work_of(scs, True, True) == [4e5, 3.6e6, 3.6e6, 8e5, 7.2e6, 7.2e6]
    assert reproduce.work_of(scs, False, False) == [4e5, 4e5, 8e5, 8e5]


def test_precompile_says_which_process_ended_and_how(tmp_path, monkeypatch):
    monkeypatch.setattr(cli_precompile, "WHAT", {"ok": "the good kind", "bad": "the bad kind"})
    errs, procs = {k: tmp_path / f"{k}.err" for k in ("ok", "bad")}, {}
    for k, code in (("ok", "pass"), ("bad", "import sys; sys.exit('numba said no')")):
        with open(errs[k], "w", encoding="utf-8") as err:
            procs[k] = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=err)
    lines = []
    errors = cli_precompile._wait(procs, errs, cli_precompile.time.perf_counter(), lines.append)
    assert errors == [("bad", "numba said no\n")]
    assert len(lines) == 2 and all(re.fullmatch(r"dftc: the (good|bad) kind \((ok|bad)\) (compiled|failed) "
                                                r"after \d+ s; [12] of 2 done", s) for s in lines)
    assert any("the bad kind (bad) failed" in s for s in lines) and any("(ok) compiled" in s for s in lines)
