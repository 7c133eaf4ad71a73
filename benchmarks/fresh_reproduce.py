"""`make bench-fresh`: the quickstart's `make reproduce` on a fresh clone, timed by phase.

Clones this checkout's HEAD into a temporary folder and runs there, with an empty user cache
(DFTC_CACHE_DIR) and the installed cache beside the new .venv, the three steps `make reproduce`
runs: the .venv and the install (`make .venv/.installed`), `dftc precompile --if-missing`, and
`dftc reproduce --out out`. Prints and writes benchmarks/fresh_reproduce.json: each phase's wall
time and their sum (make_reproduce_fresh_s), with the machine. Packages come from wherever pip is
configured to take them; the first install on a machine also fills pip's own cache.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def _timed(cmd: list[str], cwd: Path, env: dict) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=cwd, env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def measure() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        clone, cache = Path(tmp) / "dftc", Path(tmp) / "cache"
        subprocess.run(["git", "clone", "--quiet", "--local", str(ROOT), str(clone)], check=True)
        env = {k: v for k, v in os.environ.items() if k not in ("DFTC_PRECOMPILED", "VIRTUAL_ENV", "PYTHONPATH")}
        env["DFTC_CACHE_DIR"] = str(cache)
        bin_ = clone / ".venv" / "bin"
        res = {"install_s": _timed(["make", ".venv/.installed"], clone, env),
               "precompile_s": _timed([str(bin_ / "dftc"), "precompile", "--if-missing"], clone, env),
               "reproduce_s": _timed([str(bin_ / "dftc"), "reproduce", "--out", "out"], clone, env)}
    res["make_reproduce_fresh_s"] = sum(res.values())
    return res


def main() -> int:
    sys.path.insert(0, str(ROOT / "src"))
    from dftc.io.machine import describe
    res = {"machine": describe(), **measure()}
    (HERE / "fresh_reproduce.json").write_text(json.dumps(res, indent=2) + "\n")
    print(json.dumps({k: v for k, v in res.items() if k != "machine"}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
