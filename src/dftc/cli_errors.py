"""The options before the command (``--plugin``, ``--debug``, ``--verbose``) and the one-line
reports of a user component that does not compile or, run uncompiled by ``--debug``, raises.

``--debug`` (or ``DFTC_DEBUG=1``) runs everything as plain Python (NUMBA_DISABLE_JIT): numba
reads that when it is imported, so a process that has imported it already runs the same command
again with the variable set. ``--verbose`` adds the full traceback above the one line.
"""
from __future__ import annotations

import os
import subprocess
import sys
import traceback
from dataclasses import dataclass, field
from pathlib import Path

from dftc.cli_parser import EXIT_COMPONENT

_PACKAGE = str(Path(__file__).resolve().parent)
_PYTHON = tuple({str(Path(p).resolve()) for p in (sys.prefix, sys.base_prefix, sys.exec_prefix)})


@dataclass
class Leading:
    """What the options before the command asked for."""

    plugins: list = field(default_factory=list)
    debug: bool = False
    verbose: bool = False


def leading(argv: list[str]) -> tuple[Leading, list[str]]:
    """Strip the options before the command: ``--plugin X`` (repeatable), ``--debug``, ``--verbose``."""
    from dftc.components.declare import DeclarationError
    opts = Leading(debug=os.environ.get("DFTC_DEBUG", "") not in ("", "0"))
    while argv:
        a = argv[0]
        if a == "--plugin":
            if len(argv) < 2:
                raise DeclarationError("--plugin: expected a module name or a .py file")
            opts.plugins.append(argv[1])
            argv = argv[2:]
            continue
        if a.startswith("--plugin="):
            opts.plugins.append(a.split("=", 1)[1])
        elif a == "--debug":
            opts.debug = True
        elif a == "--verbose":
            opts.verbose = True
        else:
            break
        argv = argv[1:]
    return opts, argv


def rerun_uncompiled(argv: list[str], in_process: bool) -> int | None:
    """Under --debug in a process whose numba compiles: the same command again, uncompiled (its
    exit code; this process's environment is left as it is); None where numba is off already."""
    from numba.core import config
    if config.DISABLE_JIT:
        return None
    env = dict(os.environ, DFTC_DEBUG="1", NUMBA_DISABLE_JIT="1")
    cmd = [sys.executable, "-m", "dftc", *argv]
    if in_process:
        return subprocess.call(cmd, env=env)
    os.execve(sys.executable, cmd, env)       # the process becomes the new one


def load_plugins(refs: list[str]) -> None:
    """Load the environment's plugins and ``refs``; one line on stderr for each plugin loaded now."""
    from dftc.components import registry
    before = set(registry.plugins())
    registry.load_environment()
    for ref in refs:
        registry.load_plugin(ref)
    for ref in registry.plugins():
        if ref in before:
            continue
        mine = registry.load_plugin(ref)
        print(f"plugin {ref}: registered {', '.join(f'{c.kind} {c.name}' for c in mine)}", file=sys.stderr)


def _user_frame(exc: BaseException):
    """The innermost frame of ``exc``'s traceback in the user's code (not dftc's, not Python's)."""
    found = None
    tb = exc.__traceback__
    while tb is not None:
        f = str(Path(tb.tb_frame.f_code.co_filename).resolve()) if not tb.tb_frame.f_code.co_filename.startswith(
            "<") else ""
        if f and not f.startswith(_PACKAGE) and not f.startswith(_PYTHON):
            found = tb
        tb = tb.tb_next
    return found


def component_failure(exc: BaseException, opts: Leading) -> int | None:
    """Report a user component's failure in one line (the traceback first with --verbose) and
    return EXIT_COMPONENT; None for an error that is not one (it propagates)."""
    from dftc.components.checks import shown
    from dftc.components.declare import ComponentCompileError
    from dftc.io.textio import one_line
    if isinstance(exc, ComponentCompileError):
        line = str(exc)
        shown_exc = exc.__cause__ or exc
    elif _loop_compile_error(exc):        # what the probe of each step alone did not find
        loc = getattr(exc, "loc", None)
        file = str(getattr(loc, "filename", "") or "")
        at = f"{shown(file)}:{loc.line}: " if file and not file.startswith(("<", _PACKAGE)) else ""
        first = next((ln.strip() for ln in str(exc).splitlines() if ln.strip() and not ln.startswith("Failed in ")),
                     type(exc).__name__)
        line = f"{at}the loop with the user components failed to compile: {first}"
        shown_exc = exc
    else:
        tb = _user_frame(exc) if opts.debug else None
        if tb is None:
            return None
        code = tb.tb_frame.f_code
        line = (f"{shown(code.co_filename)}:{tb.tb_lineno}: in {code.co_name}, run uncompiled (--debug): "
                f"{type(exc).__name__}: {exc}")
        shown_exc = exc
    if opts.verbose:
        traceback.print_exception(type(shown_exc), shown_exc, shown_exc.__traceback__, file=sys.stderr)
    print(f"dftc: error: {one_line(line)}", file=sys.stderr)
    return EXIT_COMPONENT


def _loop_compile_error(exc: BaseException) -> bool:
    """A numba compile error in a process that serves user components."""
    numba_errors = sys.modules.get("numba.core.errors")
    if numba_errors is None or not isinstance(exc, numba_errors.NumbaError):
        return False
    from dftc.components import registry
    return any(not c.builtin for c in registry.components())
