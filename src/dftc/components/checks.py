"""What registering a component checks in its step functions, before anything compiles.

From the functions' bytecode (nothing is run): the parameters of its kind's signature, the
fields it reads of the records the loop hands it (``JointSignals``, ``Bases``: an attribute of
the parameter that receives one), and that a step returns a value. Each mistake is one line
that starts with the user's file and line; a misspelt field gets its close matches and the
record's full list of fields.
"""
from __future__ import annotations

import difflib
import dis
import linecache
import os

from dftc.components.signals import Bases, JointSignals

# each kind's functions, as the compiled loop calls them (engine/generate.py)
SIGNATURES = {
    ("controller", "step"): ("p", "x", "w", "s", "m", "b", "Ts"),
    ("observer", "step"): ("p", "x", "w", "s", "m", "b", "Ts"),
    ("observer", "update"): ("p", "x", "w", "s", "m", "b", "u", "Ts"),
    ("fault", "step"): ("p", "x", "k", "prog", "t", "s", "q", "dq", "tau"),
}
RECORDS = {3: JointSignals, 5: Bases}       # the parameters of an observer's or a controller's that are records
RETURNS = {"controller": "the torque command u [N m]", "observer": "the fault estimate f_hat [N m]",
           "fault": "the torque its actuator delivers [N m]"}
_VARARGS, _VARKEYWORDS = 0x04, 0x08          # code flags


def shown(path: str) -> str:
    """``path`` relative to the working folder when it lies inside it."""
    try:
        rel = os.path.relpath(path)
    except ValueError:
        return path
    return path if rel.startswith("..") else rel


def def_line(code) -> int:
    """The line of a function's ``def`` (``co_firstlineno`` is its first decorator's)."""
    for n in range(code.co_firstlineno, code.co_firstlineno + 40):
        if linecache.getline(code.co_filename, n).lstrip().startswith(("def ", "async def ")):
            return n
    return code.co_firstlineno


def where(code, line: int | None = None) -> str:
    return f"{shown(code.co_filename)}:{def_line(code) if line is None else line}"


def check_functions(c, what: str, fail) -> None:
    """Check component ``c``'s step (and update): ``fail(message)`` raises (a DeclarationError)."""
    for which in ("step", "update"):
        fn = getattr(c, which)
        if fn is None:
            continue
        code = getattr(getattr(fn, "py_func", fn), "__code__", None)
        if code is None:
            fail(f"{what}: {which} must be a Python function compiled with numba's @njit")
        expected = SIGNATURES[c.kind, which]
        _signature(code, expected, which, c.kind, what, fail)
        if c.kind != "fault":
            _fields(code, what, fail)
        if which == "step":
            _returns(code, which, c.kind, what, fail)


def _signature(code, expected: tuple, which: str, kind: str, what: str, fail) -> None:
    n = code.co_argcount
    got = code.co_varnames[:n]
    form = f"{_a(kind)} {kind}'s {which} is {which}({', '.join(expected)})"
    if code.co_flags & (_VARARGS | _VARKEYWORDS) or code.co_kwonlyargcount:
        fail(f"{where(code)}: {what}: {which} takes *args, **kwargs or keyword-only parameters; {form}")
    if n != len(expected):
        fail(f"{where(code)}: {what}: {which}({', '.join(got)}) takes {n} parameters; {form}, {len(expected)} "
             "parameters")
    for i, name in enumerate(got):
        if name != expected[i] and name in expected:
            fail(f"{where(code)}: {what}: {which}'s parameter {i + 1} is named {name}, but the loop hands {name} "
                 f"as parameter {expected.index(name) + 1}; {form}")


def _fields(code, what: str, fail) -> None:
    """Attribute reads of the parameters that receive records must be the records' fields."""
    watched = {code.co_varnames[i]: rec for i, rec in RECORDS.items() if i < code.co_argcount}
    line, target = code.co_firstlineno, None
    instructions = list(dis.get_instructions(code))
    for ins in instructions:                  # a reassigned parameter may hold anything
        if ins.opname == "STORE_FAST" and ins.argval in watched:
            del watched[ins.argval]
    for ins in instructions:
        start = ins.line_number if ins.starts_line is True else ins.starts_line     # Python 3.13: a flag
        if start is not None and start is not False:
            line = start
        at = getattr(getattr(ins, "positions", None), "lineno", None) or line
        if ins.opname in ("LOAD_ATTR", "LOAD_METHOD", "STORE_ATTR", "DELETE_ATTR") and target in watched:
            rec = watched[target]
            fields = rec._fields
            if ins.opname in ("STORE_ATTR", "DELETE_ATTR"):
                fail(f"{where(code, at)}: {what}: sets {target}.{ins.argval}; the {rec.__name__} it is handed are read "
                     "only (keep what changes in the component's state x)")
            if ins.argval not in fields:
                close = difflib.get_close_matches(ins.argval, fields, n=3, cutoff=0.6)
                hint = f" (did you mean {' or '.join(close)}?)" if close else ""
                fail(f"{where(code, at)}: {what}: {target}.{ins.argval}: {rec.__name__} has no field "
                     f"{ins.argval!r}{hint}; its fields: {', '.join(fields)}")
        if ins.opname.startswith("LOAD_FAST"):
            target = ins.argval[-1] if isinstance(ins.argval, tuple) else ins.argval
        elif ins.opname != "COPY":
            target = None


def _returns(code, which: str, kind: str, what: str, fail) -> None:
    """A step must return its value somewhere (an implicit ``return None`` everywhere is a mistake)."""
    last = None
    for ins in dis.get_instructions(code):
        if ins.opname == "RETURN_VALUE" and not (last is not None and last.opname == "LOAD_CONST"
                                                 and last.argval is None):
            return
        if ins.opname == "RETURN_CONST" and ins.argval is not None:
            return
        last = ins
    fail(f"{where(code)}: {what}: {which} returns nothing; {_a(kind)} {kind}'s {which} returns {RETURNS[kind]}")


def _a(word: str) -> str:
    return "an" if word[0] in "aeiou" else "a"
