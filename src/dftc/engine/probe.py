"""A user component's step compiled alone on the loop's argument types, before the loop is.

Typing the step by itself takes about a second where the loop takes tens: a step that does
not compile (a type numba cannot unify, a field it lacks) is refused here, in one line that
names the user's file and line (numba's own location of the error) and numba's message. The
same probe's code tells whether the step allocates (it calls numba's allocator).
"""
from __future__ import annotations

# read by compiled code: whether a step allocates sets the reference counting the loop is compiled with

import re
from pathlib import Path

from numba import njit
from numba.core import config, errors, types

from dftc.components.checks import shown, where
from dftc.components.declare import ComponentCompileError
from dftc.components.signals import Bases, JointSignals
from dftc.engine.slots import step_types

_DURING = re.compile(r"During: typing of [^\n]* at (\S[^\n]*?) \((\d+)\)")
_ALLOCATORS = ("NRT_MemInfo_alloc", "NRT_MemInfo_new", "NRT_Allocate", "NRT_MemInfo_varsize_alloc")
_NOISE = re.compile(r" for '[^']*', defined at .*$")
_PACKAGE = str(Path(__file__).resolve().parents[1])
_UNKNOWN = re.compile(r"Unknown attribute '([^']+)' of type (JointSignals|Bases)")


def _ours(file: str) -> bool:
    """A place in dftc's own code, numba's or a generated function's, not the user's."""
    return file.startswith("<") or "site-packages" in file or file.startswith(_PACKAGE)


def _probe(fn, n: int):
    """A function of ``n`` arguments that calls ``fn`` on them (so that an inlined step compiles)."""
    args = ", ".join(f"a{i}" for i in range(n))
    space = {"fn": fn}
    exec(f"def probe({args}):\n    return fn({args})\n", space)    # our own text: no input
    return space["probe"]


def message(c, which: str, exc: errors.NumbaError) -> str:
    """One line: the user's file and line where numba places the error, and numba's message."""
    fn = getattr(c, which)
    code = getattr(fn, "py_func", fn).__code__
    loc = getattr(exc, "loc", None)
    places = [(f, int(n)) for f, n in _DURING.findall(str(exc))]     # innermost first (a callee's line)
    places.append((str(getattr(loc, "filename", "") or ""), getattr(loc, "line", None) or 0))
    users = [(f, n) for f, n in places if f and n and not _ours(f)]
    at = f"{shown(users[0][0])}:{users[0][1]}" if users else where(code)
    lines = [ln.strip() for ln in str(getattr(exc, "msg", exc)).splitlines() if ln.strip()]
    text = next((ln for ln in lines if not ln.startswith(("Failed in ", "No implementation", "During:"))),
                lines[0] if lines else type(exc).__name__)
    if text.startswith(">>> "):          # numba's "No implementation of function ... found for signature:"
        text = f"no implementation of {text[4:]}"
    text = _NOISE.sub("", text)
    unknown = _UNKNOWN.search(text)
    if unknown:
        rec = JointSignals if unknown.group(2) == "JointSignals" else Bases
        text = f"{unknown.group(2)} has no field {unknown.group(1)!r}; its fields: {', '.join(rec._fields)}"
    return f"{at}: {c.kind} {c.name!r}: {which} failed to compile: {text}"


def allocates(component) -> bool:
    """True if a user observer's or controller's step (or update) needs numba's reference counting:
    its compiled code allocates (an array, a string). Raises ComponentCompileError for one, or a
    fault's step, that does not compile or returns something else than a number. The built-ins
    are not probed. (One probe compiled without reference counting, then another with it, would
    find the first one's failed typing cached in numba.)"""
    if component.builtin or config.DISABLE_JIT:
        return False
    counted = False
    for which in ("step", "update"):
        fn = getattr(component, which)
        if fn is None:
            continue
        sig = step_types(component.kind, which)     # the types the loop calls it with
        probe = njit(_probe(fn, len(sig)))
        try:
            probe.compile(sig)
        except errors.NumbaError as exc:
            raise ComponentCompileError(message(component, which, exc)) from exc
        returned = probe.overloads[sig].signature.return_type
        if which == "step" and not isinstance(returned, (types.Float, types.Integer)):
            raise ComponentCompileError(f"{where(getattr(fn, 'py_func', fn).__code__)}: {component.kind} "
                                        f"{component.name!r}: step returns {returned}, not a number")
        ir = probe.inspect_llvm(sig)
        counted |= component.kind != "fault" and any(f"@{n}" in ir for n in _ALLOCATORS)
    return counted


_checked: set = set()


def check_registered() -> None:
    """Compile every registered user component's steps alone (``allocates``), in this process, once
    per step: a campaign's or a tune's driver, or ``dftc validate``, finds a step that does not
    compile (ComponentCompileError) before any worker or run does."""
    from dftc.components import registry
    for c in registry.components():
        key = (c.kind, c.name, id(c.step), id(c.update))
        if c.builtin or key in _checked:
            continue
        allocates(c)
        _checked.add(key)
