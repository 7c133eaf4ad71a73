"""`dftc precompile`: compile the engine ahead of the first run, into the installed cache.

``make`` runs it right after installing (the Makefile's install step), so that a first
``dftc run`` loads the compiled loop instead of waiting for numba. The kernels of the built-in
components for both kinds of arm (the closed-form configuration A, serial chains) are compiled
in two processes at once, each running what ``dftc run`` runs (the scenario, its fault-free
twin, the metrics and the figures) on a short variant of a shipped scenario. They go to the
installed cache (``_cache.installed_dir()``), from which each new user cache is seeded
(``_cache.configure``); components registered later compile on their first use, as before.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# one shipped scenario per kind of compiled loop
KINDS = ("paper_config_a", "paper_config_b")
WHAT = {"paper_config_a": "the closed-form 2-joint arm", "paper_config_b": "serial chains"}
HEARTBEAT = 15.0     # s between the lines that say what is still compiling
DURATION = 0.02      # s: long enough for a sample, a recorded sample and the fault


def warm(name: str, out: Path) -> None:
    """Run a short variant of shipped scenario ``name`` as ``dftc run`` does, into ``out``."""
    from dftc.cli_run import run_scenarios
    from dftc.io.scenario import shipped
    sc = shipped(name)
    sc = sc.replace({"simulation.duration": DURATION,
                     "faults": [dict(f, onset=DURATION / 2) for f in sc.to_dict()["faults"]]})
    run_scenarios([sc], out, log=lambda line: None)


def _wait(procs: dict, errs: dict, t0: float, log) -> list[tuple[str, str]]:
    """Wait for every process (kind -> Popen writing its stderr into the file errs[kind]), with a line
    as each ends and every HEARTBEAT s; (kind, stderr) of those that failed."""
    errors, left, beat = [], dict(procs), t0
    while left:
        for name, p in list(left.items()):
            if p.poll() is None:
                continue
            del left[name]
            if p.returncode != 0:
                errors.append((name, Path(errs[name]).read_text(encoding="utf-8", errors="replace")))
            log(f"dftc: {WHAT[name]} ({name}) {'compiled' if p.returncode == 0 else 'failed'} after "
                f"{time.perf_counter() - t0:.0f} s; {len(procs) - len(left)} of {len(procs)} done")
        now = time.perf_counter()
        if left and now - beat >= HEARTBEAT:
            beat = now
            log(f"dftc: still compiling {', '.join(WHAT[k] for k in left)} ({now - t0:.0f} s)")
        time.sleep(0.2 if left else 0.0)
    return errors


class PrecompileError(RuntimeError):
    """Compiling ahead failed; the message names the kind of arm or the folder."""


DONE = "complete"     # written into the installed cache's folder once every kind compiled


def precompile(if_missing: bool = False, log=print) -> float:
    """Compile every kind into the installed cache, in parallel; returns the wall time [s].
    ``if_missing``: nothing to do where the cache for these sources is complete."""
    from dftc import _cache
    into = _cache.installed_dir()
    if into is None:
        raise PrecompileError("precompile: DFTC_PRECOMPILED is \"none\" (no installed cache); "
                              "unset it or name a folder")
    done = into / _cache.source_hash() / DONE
    if if_missing and done.exists():
        return 0.0
    try:
        into.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PrecompileError(f"precompile: cannot write the installed cache {into} ({exc.strerror}); "
                              "set DFTC_PRECOMPILED to a writable folder") from None
    env = dict(os.environ, DFTC_CACHE_DIR=str(into))
    t0 = time.perf_counter()
    log(f"dftc: compiling the engine's built-in components for {', '.join(WHAT[k] for k in KINDS)}, "
        f"{len(KINDS)} processes at once (a few minutes, once per installed version) ...")
    with tempfile.TemporaryDirectory() as tmp:
        errs, procs = {name: Path(tmp) / f"{name}.err" for name in KINDS}, {}
        for name in KINDS:
            with open(errs[name], "w", encoding="utf-8") as err:
                procs[name] = subprocess.Popen(
                    [sys.executable, "-c", f"from dftc.cli_precompile import warm; "
                     f"from pathlib import Path; warm({name!r}, Path({tmp!r}) / {name!r})"],
                    env=env, stdout=subprocess.DEVNULL, stderr=err)
        errors = _wait(procs, errs, t0, log)
    wall = time.perf_counter() - t0
    if errors:
        name, err = errors[0]
        last = (err.strip().splitlines() or ["no message"])[-1]
        raise PrecompileError(f"precompile: compiling for {name} failed: {last}")
    done.write_text(f"{wall:.1f} s\n", encoding="utf-8")
    log(f"dftc: compiled the engine into {into / _cache.source_hash()} in {wall:.1f} s")
    return wall
