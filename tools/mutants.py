"""Mutation check: each documented single-line mutant of src/ must be killed by the tests named for it.

    python tools/mutants.py                 # every mutant of tools/mutants.toml (make mutants)
    python tools/mutants.py --only eq21_printed_sign eq55_printed_sign
    python tools/mutants.py --all           # the whole test suite against each mutant instead
    python tools/mutants.py --list

A mutant is (file, exact original text, replacement, reason, tests). The runner copies src/ to a
work folder, checks that every mutant's text occurs exactly once there, runs the named tests on
the unmutated copy (they must pass), then for each mutant applies it alone, runs its tests with
the copy first on PYTHONPATH (the installed package is an editable one: each run checks that
``import dftc`` loads the copy) and restores the file. A mutant is killed when a test fails (or
the run errors or times out), survived when every test passes.

numba: the compiled engine's cache folder is keyed by a hash of the engine's sources
(src/dftc/_cache.py), so a mutant of an engine file compiles into a folder of its own, which is
removed after it; the copy keeps its path and file times between runs, so the unmutated engine
is compiled once and then loaded. Exit status: 0 if every mutant was killed, 1 if one survived,
its text no longer matches, or the unmutated tests fail; 2 for bad arguments.
"""
from __future__ import annotations

import argparse
import hashlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LIST = Path(__file__).with_name("mutants.toml")

# pytest exit codes: 0 all passed, 1 some failed, 2 interrupted (collection errors), 5 nothing collected
PASSED, FAILED, INTERRUPTED = 0, 1, 2
NOT_THE_COPY = 97     # the runner's own: import dftc did not load the mutated copy

RUNNER = f"""\
import sys, dftc
src = sys.argv[1]
if not dftc.__file__.startswith(src):
    print(f"mutants: import dftc loaded {{dftc.__file__}}, not the copy under {{src}}", file=sys.stderr)
    sys.exit({NOT_THE_COPY})
import pytest
sys.exit(pytest.main(sys.argv[2:]))
"""


@dataclass(frozen=True)
class Mutant:
    name: str
    file: str          # relative to the repository root, under src/
    original: str
    replacement: str
    reason: str
    tests: tuple[str, ...]


def load(path: Path = LIST) -> list[Mutant]:
    """The mutant list; a malformed entry is an error naming it."""
    raw = tomllib.loads(path.read_text(encoding="utf-8"))
    out, seen = [], set()
    for k, m in enumerate(raw.get("mutant", [])):
        missing = {"name", "file", "original", "replacement", "reason", "tests"} - set(m)
        if missing:
            raise SystemExit(f"mutants: {path.name}: mutant[{k}]: missing {', '.join(sorted(missing))}")
        if m["name"] in seen:
            raise SystemExit(f"mutants: {path.name}: mutant[{k}]: name {m['name']!r} used twice")
        if not m["file"].startswith("src/") or m["original"] == m["replacement"] or not m["tests"]:
            raise SystemExit(f"mutants: {path.name}: {m['name']}: needs a file under src/, a replacement that "
                             "differs from the original and at least one test")
        seen.add(m["name"])
        out.append(Mutant(m["name"], m["file"], m["original"], m["replacement"], m["reason"], tuple(m["tests"])))
    return out


def work_folder() -> Path:
    """A stable folder per checkout, so that the unmutated copy's compiled engine is reused."""
    tag = hashlib.sha256(str(ROOT).encode()).hexdigest()[:12]
    return Path(tempfile.gettempdir()) / f"dftc-mutants-{tag}"


def sync_copy(work: Path) -> Path:
    """work/src = the repository's src/ (file times kept, so unchanged files keep their caches)."""
    src, dst = ROOT / "src", work / "src"
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info")
    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(src, dst, ignore=ignore, copy_function=shutil.copy2)
    return dst


def check_texts(mutants: list[Mutant], copy_root: Path) -> list[str]:
    """Problems: a mutant whose original text does not occur exactly once in its file."""
    bad = []
    for m in mutants:
        path = copy_root.parent / m.file
        if not path.is_file():
            bad.append(f"{m.name}: {m.file}: no such file")
            continue
        count = path.read_text(encoding="utf-8").count(m.original)
        if count != 1:
            bad.append(f"{m.name}: {m.file}: the original text occurs {count} times, expected once: {m.original!r}")
    return bad


def environment(copy_src: Path, work: Path) -> dict:
    """The copy first on PYTHONPATH, and the runner's own numba cache root."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(copy_src) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["DFTC_CACHE_DIR"] = str(work / "numba")
    return env


def engine_cache(copy_src: Path, work: Path) -> str:
    """The name of the unmutated copy's numba cache folder (the hash of its engine sources)."""
    code = "from dftc import _cache; print(_cache.CACHE_DIR.name)"
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=environment(copy_src, work),
                          capture_output=True, text=True, check=True)
    return proc.stdout.strip()


def run_tests(copy_src: Path, work: Path, tests: list[str], timeout: float) -> tuple[int, list[str], float, str]:
    """Run pytest on ``tests`` against the copy: (exit code, failing test ids, seconds, output tail)."""
    env = environment(copy_src, work)
    cmd = [sys.executable, "-c", RUNNER, str(copy_src), "-q", "-p", "no:cacheprovider", "-rfE",
           "--no-header", *tests]
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return -1, [f"timed out after {timeout:g} s"], time.perf_counter() - t0, ""
    out = proc.stdout + proc.stderr
    failing = re.findall(r"^(?:FAILED|ERROR) (\S+)", out, flags=re.MULTILINE)
    return proc.returncode, failing, time.perf_counter() - t0, out[-3000:]


def killers(failing: list[str]) -> str:
    """The failing tests, one entry per test function with the number of its failing cases."""
    counts: dict[str, int] = {}
    for node in failing:
        name = node.split("[", 1)[0]
        counts[name] = counts.get(name, 0) + 1
    return ", ".join(f"{n} ({c})" if c > 1 else n for n, c in counts.items())


def prune_caches(work: Path, keep: set[str]) -> None:
    """Remove the numba cache folders of mutated engines (every folder not in ``keep``)."""
    root = work / "numba"
    if root.is_dir():
        for d in root.iterdir():
            if d.name not in keep:
                shutil.rmtree(d, ignore_errors=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="tools/mutants.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="+", metavar="NAME", help="run these mutants only")
    ap.add_argument("--all", action="store_true", help="run the whole test suite against each mutant")
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    ap.add_argument("--timeout", type=float, default=1200.0, help="seconds per test run (default 1200)")
    ap.add_argument("--file", type=Path, default=LIST, help="the mutant list (default tools/mutants.toml)")
    args = ap.parse_args(argv)
    if not args.file.is_file():
        print(f"mutants: --file: no such file {str(args.file)!r}", file=sys.stderr)
        return 2
    mutants = load(args.file)
    if args.list:
        for m in mutants:
            print(f"{m.name:34s} {m.file}: {m.reason}")
        return 0
    if args.only:
        unknown = sorted(set(args.only) - {m.name for m in mutants})
        if unknown:
            print(f"mutants: --only: unknown mutant {unknown[0]!r} (see --list)", file=sys.stderr)
            return 2
        mutants = [m for m in mutants if m.name in args.only]

    t_start = time.perf_counter()
    work = work_folder()
    work.mkdir(parents=True, exist_ok=True)
    copy_src = sync_copy(work)
    stale = check_texts(mutants, copy_src)
    for line in stale:
        print(f"mutants: stale: {line}", file=sys.stderr)
    live = [m for m in mutants if not any(line.startswith(m.name + ":") for line in stale)]

    def tests_of(m: Mutant) -> list[str]:
        return ["tests"] if args.all else list(m.tests)

    keep = {engine_cache(copy_src, work)}
    prune_caches(work, keep)          # the caches of engines that are no longer the source's
    baseline = sorted({t for m in live for t in tests_of(m)})
    print(f"mutants: {len(live)} mutants in {copy_src}; the unmutated tests first ({len(baseline)} targets) ...",
          flush=True)
    code, failing, secs, tail = run_tests(copy_src, work, baseline, args.timeout)
    if code != PASSED:
        print(tail, file=sys.stderr)
        print(f"mutants: the unmutated tests do not pass (exit {code}: {', '.join(failing[:5])}); nothing to measure",
              file=sys.stderr)
        return 1
    print(f"mutants: unmutated tests pass ({secs:.0f} s)", flush=True)

    rows = []
    for m in live:
        path = copy_src.parent / m.file
        original = path.read_bytes()
        stat = path.stat()
        path.write_text(original.decode("utf-8").replace(m.original, m.replacement, 1), encoding="utf-8")
        try:
            code, failing, secs, tail = run_tests(copy_src, work, tests_of(m), args.timeout)
        finally:
            path.write_bytes(original)
            os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns))   # the unmutated caches stay valid
            prune_caches(work, keep)
        if code == PASSED:
            status, by = "SURVIVED", "every named test passed"
        elif code in (FAILED, INTERRUPTED) or code == -1:
            status, by = "killed", killers(failing) or "collection error"
        else:
            status, by = "ERROR", f"pytest exit {code}"
            print(tail, file=sys.stderr)
        rows.append((m, status, by, secs))
        print(f"{status:8s} {m.name:34s} {secs:6.0f} s  {by}", flush=True)

    print(f"\nmutants: {sum(r[1] == 'killed' for r in rows)} of {len(mutants)} killed, "
          f"{sum(r[1] == 'SURVIVED' for r in rows)} survived, {len(stale)} stale, "
          f"{sum(r[1] == 'ERROR' for r in rows)} errors; {time.perf_counter() - t_start:.0f} s in all")
    return 0 if all(r[1] == "killed" for r in rows) and not stale else 1


if __name__ == "__main__":
    sys.exit(main())
