"""Hypothesis profiles, and the harness the fuzz tests (tests/test_fuzz_*.py) share.

Profiles, chosen by the environment variable ``DFTC_HYPOTHESIS_PROFILE``:

* ``default`` (``make test``): few examples, derandomized and without an example
  database, so that every run of the suite draws the same inputs;
* ``fuzz`` (``make fuzz``): many random examples, failures kept in the
  ``.hypothesis/`` database and replayed first next time.

A fuzz test's budget is a share of the profile's ``max_examples`` (:func:`budget`).

The harness runs ``dftc.cli.main`` in-process and checks the property every
input must satisfy (:func:`check_outcome`): a clean refusal (exit 2, one
stderr line ``dftc: error: <field or file>: ...``), a completed run (exit 0),
or a clean divergence (exit 1, a message on stderr, metrics.json with
``completed: false`` and the partial trace). Any other exception, a printed
traceback or a numpy/Python warning fails the example.
"""
from __future__ import annotations

import contextlib
import io
import json
import math
import os
import re
import signal
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from hypothesis import HealthCheck, event, settings
from hypothesis.control import currently_in_test_context

_SLOW_OK = [HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much,
            HealthCheck.large_base_example]
settings.register_profile("default", max_examples=20, derandomize=True, database=None, deadline=None,
                          print_blob=True, suppress_health_check=_SLOW_OK)
settings.register_profile("fuzz", max_examples=2000, deadline=None, print_blob=True,
                          suppress_health_check=_SLOW_OK)
PROFILE = os.environ.get("DFTC_HYPOTHESIS_PROFILE", "default")
settings.load_profile(PROFILE)
FUZZ = PROFILE == "fuzz"     # the long profile: costly variants (figures) are drawn too


def budget(share: float) -> int:
    """``share`` of the loaded profile's max_examples (at least 2)."""
    return max(2, round(settings.default.max_examples * share))


# TOML writing: helpers.to_toml (re-exported for the fuzz tests)
from helpers import RawToml, to_toml as toml_text  # noqa: E402,F401


# ----------------------------------------------------------------------------- running the CLI

class Hang(Exception):
    """An example ran past the watchdog: a hang or a runaway run."""


@contextlib.contextmanager
def watchdog(seconds: float):
    """Raise Hang in the main thread after ``seconds`` (a generous bound that only a hang reaches)."""
    def fire(signum, frame):
        raise Hang(f"no result after {seconds:g} s")
    old = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@dataclass
class Outcome:
    argv: list
    code: int
    out: str
    err: str
    warnings: list = field(default_factory=list)


def run_cli(argv, timeout: float | None = None) -> Outcome:
    """``dftc.cli.main(argv)`` in-process; stdout, stderr and warnings captured. Exceptions other than
    SystemExit propagate (they are the failures the fuzz tests look for). The watchdog (default 30 s
    for validate, else 300 s: a first run may compile the engine) only catches hangs."""
    argv = [str(a) for a in argv]
    if timeout is None:
        timeout = 30.0 if argv[:1] == ["validate"] else 300.0
    out, err = io.StringIO(), io.StringIO()
    from dftc import cli
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), watchdog(timeout):
            try:
                code = cli.main(argv)
            except SystemExit as exc:
                code = 0 if exc.code is None else exc.code
    shown = [f"{w.category.__name__}: {w.message} ({w.filename}:{w.lineno})" for w in caught
             if issubclass(w.category, (RuntimeWarning, SyntaxWarning, UserWarning))]
    return Outcome(argv, code, out.getvalue(), err.getvalue(), shown)


# the field a message names: dotted keys, [k] for an entry ("robot.joints[1].friction.viscous")
FIELD = re.compile(r"(?:[^\s:.\[\]]+(?:\[\d+\])*)(?:\.[^\s:.\[\]]+(?:\[\d+\])*)*")
ERROR_LINE = re.compile(r"dftc(?: [a-z]+)?: error: (.*)")
ARGPARSE = ("argument ", "--", "unrecognized arguments", "the following arguments are required", "invalid choice",
            "ambiguous option", "expected one argument")   # the parser's own messages name the argument


def named_field(message: str) -> str | None:
    """The field path a one-line error message starts with, or None."""
    m = FIELD.match(message)
    return m.group(0) if m and message[m.end():m.end() + 2] == ": " else None


def related(reported: str, mutated: str) -> bool:
    """Whether an error about ``reported`` is about the change at ``mutated``: one of them contains
    the other, the reported field sits in the table that holds the mutated one, or the error is
    about the whole scenario."""
    def inside(a, b):  # a is b or a field below it
        return a == b or a.startswith(b + ".") or a.startswith(b + "[")
    if reported == "scenario":        # a limit on the whole document (its size)
        return True
    parent = re.sub(r"(?:\.[^.\[\]]+|\[\d+\])$", "", mutated)
    return inside(mutated, reported) or inside(reported, mutated) or (parent != mutated and inside(reported, parent))


def check_refusal(res: Outcome, *, field: str | None = None, files=()) -> str:
    """Exit 2 with exactly one stderr line ``dftc: error: <field or file>: ...``; returns the message."""
    assert res.code == 2, f"expected exit 2 for {res.argv}, got {res.code}\nstdout: {res.out}\nstderr: {res.err}"
    lines = res.err.splitlines()
    assert len(lines) == 1, f"expected one stderr line, got {len(lines)}:\n{res.err}"
    m = ERROR_LINE.fullmatch(lines[0])
    assert m, f"not a 'dftc: error: ' line: {lines[0]!r}"
    message = m.group(1)
    by_file = any(message.startswith(f"{f}:") or message.startswith(f"'{f}':") for f in map(str, files))
    by_argument = lines[0].startswith("dftc ") or message.startswith(ARGPARSE)
    name = named_field(message)
    assert by_file or by_argument or name, f"the error names no field, file or argument: {lines[0]!r}"
    if field is not None and not by_file and not by_argument:
        assert name and related(name, field), \
            f"the error is about {name!r}, the bad input is at {field!r}: {lines[0]!r}"
    return message


def _completed_runs(out_dir: Path, names) -> dict:
    metrics = {}
    for name in names:
        path = out_dir / name / "metrics.json"
        assert path.is_file(), f"no {path}"
        text = path.read_text(encoding="utf-8")
        assert "NaN" not in text and "Infinity" not in text, f"{path} is not strict JSON"
        metrics[name] = json.loads(text)
        assert (out_dir / name / "trace.npz").is_file(), f"no trace.npz beside {path}"
    return metrics


def check_outcome(res: Outcome, *, command: str, must_refuse: bool = False, field: str | None = None,
                  files=(), out_dir: Path | None = None, names=()) -> int:
    """The fuzz property: exit 2 (clean refusal), 0 (completed) or 1 (clean divergence, runs only).

    ``must_refuse``: the input is known to be bad, so only exit 2 passes (``field``: where it is bad).
    ``names``, ``out_dir``: the scenario names of a run and its output folder.
    """
    if currently_in_test_context():
        event(f"exit {res.code}")        # shown by --hypothesis-show-statistics
    for text in (res.out, res.err):
        assert "Traceback" not in text, text
    assert not res.warnings, f"warnings printed for {res.argv}: {res.warnings}"
    if must_refuse or res.code == 2:
        check_refusal(res, field=field if must_refuse else None, files=files)
        return 2
    assert res.code in (0, 1), f"exit {res.code} for {res.argv}\n{res.err}"
    if command == "validate":
        assert res.code == 0 and res.err == "", res.err
        assert re.fullmatch(r".+: valid \(\d+ joints, \d+ faults\)\n", res.out), res.out
        return 0
    if command != "run":
        return res.code
    metrics = _completed_runs(out_dir, names)
    diverged = [n for n, m in metrics.items() if m["completed"] is not True]
    if res.code == 0:
        assert not diverged, f"exit 0 but {diverged} did not complete"
        for m in metrics.values():
            assert m["simulated_time"] == m["duration"] or math.isclose(m["simulated_time"], m["duration"],
                                                                        rel_tol=1e-9, abs_tol=1e-12), m
    else:
        assert diverged, "exit 1 but every run completed"
        for n in diverged:
            m = metrics[n]
            assert m["completed"] is False and m["message"], m
            assert f"dftc: {n}: " in res.err, f"no divergence message for {n} on stderr:\n{res.err}"
    return res.code


# ----------------------------------------------------------------------------- expression texts

@dataclass(frozen=True)
class Expr:
    """A generated expression of the allowed grammar, with what parse must find in it.

    ``depth``: AST depth as expr.parse counts it; ``stack``: postfix stack slots it needs;
    ``bad_const``: holds a numeric constant beyond the float range.
    """
    text: str
    depth: int
    stack: int
    bad_const: bool = False
    constant: bool = True      # no variable: the same value at every q, dq, t, tau


def _leaf_number(x) -> Expr:
    text = repr(x) if isinstance(x, float) else str(x)
    bad = isinstance(x, float) and not math.isfinite(float(text))
    return Expr(text, 1, 1, bad)


def expression_strategies():
    """(valid, any) strategies of Expr: random ASTs of the allowed grammar, and the same with
    constants beyond the float range, 60-deep unary chains and 40-high operand stacks."""
    from hypothesis import strategies as st
    numbers = st.one_of(
        st.integers(0, 10**6),
        st.floats(0.0, 1e308, allow_nan=False, allow_infinity=False),
        st.sampled_from([0, 1, 2, 10, 0.5, 1e-300, 5e-324, 1e300, 1.7976931348623157e308]),
    ).map(_leaf_number)
    names = st.sampled_from(["q", "dq", "t", "tau", "pi", "e"]).map(
        lambda n: Expr(n, 1, 1, constant=n in ("pi", "e")))
    leaves = st.one_of(numbers, names)

    def unary(c, op):
        return Expr(f"{op}({c.text})", c.depth + 1, c.stack, c.bad_const, c.constant)

    def binary(a, b, op):
        return Expr(f"({a.text}){op}({b.text})", 1 + max(a.depth, b.depth), max(a.stack, 1 + b.stack),
                    a.bad_const or b.bad_const, a.constant and b.constant)

    def call1(c, f):
        return Expr(f"{f}({c.text})", c.depth + 1, c.stack, c.bad_const, c.constant)

    def call2(a, b, f):
        return Expr(f"{f}({a.text}, {b.text})", 1 + max(a.depth, b.depth), max(a.stack, 1 + b.stack),
                    a.bad_const or b.bad_const, a.constant and b.constant)

    def extend(children):
        return st.one_of(
            st.builds(unary, children, st.sampled_from(["-", "+"])),
            st.builds(binary, children, children, st.sampled_from(["+", "-", "*", "/", "**"])),
            st.builds(call1, children, st.sampled_from(
                ["sin", "cos", "tan", "exp", "log", "sqrt", "abs", "tanh", "atan", "sign"])),
            st.builds(call2, children, children, st.sampled_from(["min", "max", "atan2"])),
        )

    valid = st.recursive(leaves, extend, max_leaves=24)

    def unary_chain(c, n):
        for _ in range(n):
            c = unary(c, "-")
        return c

    def stack_chain(c, n):
        for _ in range(n):
            c = binary(Expr("q", 1, 1, constant=False), c, "+")
        return c

    too_big = st.sampled_from(["1e999", "1" + "0" * 400, "9" * 320 + ".0"]).map(lambda t: Expr(t, 1, 1, True))
    hostile_leaves = st.one_of(leaves, too_big)
    anything = st.one_of(
        st.recursive(hostile_leaves, extend, max_leaves=40),
        st.builds(unary_chain, valid, st.integers(40, 70)),
        st.builds(stack_chain, valid, st.integers(25, 45)),
    )
    return valid, anything
