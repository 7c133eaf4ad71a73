"""Property-based tests of the command line's arguments (conftest.check_outcome).

Unknown subcommands and options, unknown shipped names, bad --threads with one and two files,
--out where no folder can be made (an existing file, under a regular file, in /proc), scenario
paths that are folders, FIFOs or devices (in a subprocess with a timeout: they must not block or
read forever), and random argument soups: every one ends in a clean exit 2, or a completed run.
"""
from __future__ import annotations

import contextlib
import copy
import json
import os
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import dftc
from dftc.io.scenario import SHIPPED

from conftest import ERROR_LINE, budget, check_outcome, check_refusal, run_cli, toml_text

COMMANDS = ("run", "reproduce", "configurations", "compare", "evaluate", "validate")
LONG = ("reproduce", "configurations", "evaluate")      # minutes of simulation when they run
OPTIONS = ("--out", "--threads", "--no-figures", "--no-detection", "--docs", "--no-step-check", "--help",
           "--version")
SCENARIO_A = tomllib.loads((Path(dftc.__file__).parent / "scenarios" / "paper_config_a.toml").read_text("utf-8"))


def folder(factory) -> Path:
    return Path(tempfile.mkdtemp(dir=factory.getbasetemp()))


def short_scenarios(base: Path, count: int) -> list[Path]:
    """``count`` valid 5 ms scenarios of configuration A, named a0, a1, ..."""
    paths = []
    for k in range(count):
        raw = copy.deepcopy(SCENARIO_A)
        raw["name"] = f"a{k}"
        raw["simulation"]["duration"] = 0.005
        raw["faults"][0]["onset"] = 0.001
        path = base / f"a{k}.toml"
        path.write_text(toml_text(raw), encoding="utf-8")
        paths.append(path)
    return paths


@contextlib.contextmanager
def cwd(path: Path):
    old = os.getcwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(old)


def not_an_option_prefix(token: str) -> bool:
    """argparse accepts any unambiguous prefix of a long option (--th for --threads)."""
    return not any(o.startswith(token) for o in OPTIONS if token.startswith("--") and len(token) > 2)


WORDS = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), min_size=1, max_size=12)


@settings(max_examples=budget(1))
@given(first=WORDS.filter(lambda w: w not in COMMANDS and not w.startswith("-")),
       rest=st.lists(WORDS, max_size=3))
def test_unknown_subcommand_is_refused(first, rest):
    check_refusal(run_cli([first, *rest]))


@settings(max_examples=budget(1))
@given(command=st.sampled_from(COMMANDS), option=st.from_regex(r"--x[a-z-]{0,10}|-[a-gi-z]", fullmatch=True),
       value=st.one_of(st.none(), WORDS))
def test_unknown_option_is_refused(command, option, value, tmp_path_factory):
    base = folder(tmp_path_factory)
    path, = short_scenarios(base, 1)
    argv = [command, *([path] if command in ("run", "compare", "validate") else []), option]
    argv += [] if value is None else [value]
    with cwd(base):
        check_refusal(run_cli(argv))


@pytest.mark.parametrize("argv", [[], ["run"], ["compare"], ["validate"], ["validate", "a", "b"],
                                  ["run", "--out"], ["run", "--threads"], ["reproduce", "--docs"]])
def test_missing_or_extra_arguments_are_refused(argv, tmp_path):
    with cwd(tmp_path):
        check_refusal(run_cli(argv))


NAMES = st.from_regex(r"[a-z][a-z0-9_]{0,20}", fullmatch=True).filter(lambda n: n not in SHIPPED)


@settings(max_examples=budget(1))
@given(command=st.sampled_from(["run", "validate", "compare"]), name=NAMES)
def test_unknown_shipped_name_lists_the_shipped_ones(command, name, tmp_path_factory):
    base = folder(tmp_path_factory)
    with cwd(base):
        message = check_refusal(run_cli([command, name, "--out", base / "out"] if command != "validate"
                                        else [command, name]))
    assert all(n in message for n in SHIPPED), message


THREADS = st.sampled_from(["0", "-1", "1000", "abc", "1.5", "", " ", "1e3", "9" * 30, "-0", "0x2"])


@settings(max_examples=budget(1))
@given(threads=THREADS, files=st.integers(1, 2), command=st.sampled_from(["run", "run", "compare"]))
def test_threads_out_of_range_are_refused_for_one_and_two_files(threads, files, command, tmp_path_factory):
    base = folder(tmp_path_factory)
    paths = short_scenarios(base, files if command == "run" else 1)
    res = run_cli([command, *paths, "--threads", threads, "--out", base / "out", "--no-figures"][
                  : None if command == "run" else -1])
    check_outcome(res, command=command, must_refuse=True, files=paths)
    assert "simulated" not in res.out


@settings(max_examples=budget(1))
@given(where=st.sampled_from(["file", "under_file", "proc", "proc_self", "dev_null", "long_name"]),
       files=st.integers(1, 2))
def test_out_that_cannot_be_a_folder_is_refused_before_simulating(where, files, tmp_path_factory):
    base = folder(tmp_path_factory)
    paths = short_scenarios(base, files)
    (base / "taken").write_text("x", encoding="utf-8")
    out = {"file": base / "taken", "under_file": base / "taken" / "sub", "proc": "/proc/dftc_out",
           "proc_self": "/proc/self/dftc_out", "dev_null": "/dev/null", "long_name": base / ("d" * 300)}[where]
    with cwd(base):
        res = run_cli(["run", *paths, "--out", out, "--no-figures"])
    check_outcome(res, command="run", must_refuse=True, files=paths)
    assert "simulated" not in res.out
    assert (base / "taken").read_text(encoding="utf-8") == "x"


def test_scenario_folder_is_refused(tmp_path):
    for argv in (["validate", tmp_path], ["run", tmp_path, "--out", tmp_path / "out"]):
        check_outcome(run_cli(argv), command=argv[0], must_refuse=True, files=[tmp_path])


CHILD = """
import contextlib, io, json, sys
from dftc import cli
for argv in json.loads(sys.argv[1]):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = cli.main(argv)
        except SystemExit as exc:
            code = exc.code
    print(json.dumps([argv, code, err.getvalue()]), flush=True)
"""


def test_fifo_and_devices_as_scenario_file_are_refused_without_blocking(tmp_path):
    """In one child process with a timeout: a FIFO would block the open, /dev/zero read forever."""
    fifo = tmp_path / "s.toml"
    os.mkfifo(fifo)
    argvs = [[command, str(path)] + (["--out", str(tmp_path / "out")] if command == "run" else [])
             for path in (fifo, "/dev/zero", "/dev/null", "/dev/urandom") for command in ("validate", "run")]
    res = subprocess.run([sys.executable, "-c", CHILD, json.dumps(argvs)], capture_output=True, text=True,
                         timeout=180, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    results = [json.loads(line) for line in res.stdout.splitlines()]
    assert [r[0] for r in results] == argvs
    for argv, code, err in results:
        assert code == 2, (argv, code, err)
        lines = err.splitlines()
        assert len(lines) == 1 and ERROR_LINE.fullmatch(lines[0]), err
        assert lines[0].startswith(f"dftc: error: {argv[1]}:"), lines[0]


SOUP = st.sampled_from(["--out", "--threads", "1", "2", "0", "--no-detection", "--docs", "x", "", "-",
                        "--", "--out=", "--threads=3", "paper", "a0.toml", "a1.toml", "nope.toml", ".",
                        "\u00e9", "--no-step-check", "-o"])


@settings(max_examples=budget(2))
@given(command=st.sampled_from(["run", "validate", *LONG]), tokens=st.lists(SOUP, max_size=6))
def test_argument_soup_ends_cleanly(command, tokens, tmp_path_factory):
    base = folder(tmp_path_factory)
    short_scenarios(base, 2)
    argv = [command, *tokens]
    if command in LONG:
        argv.append("--x-not-an-option")    # refused by the parser: nothing long runs
    if command == "run":
        argv.append("--no-figures")
    with cwd(base):
        res = run_cli(argv)
    named = [str(Path(t)) for t in tokens]      # Path("") is "."
    check_outcome(res, command="argv", files=named + [base / t for t in named])
