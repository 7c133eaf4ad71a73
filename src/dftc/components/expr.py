"""Safe arithmetic expressions for fault functions, e.g. ``"10*sin(2*q)*dq"``.

The text is parsed with :func:`ast.parse` and checked against a strict
whitelist; it is never executed.  Allowed are:

* numeric constants (``int`` / ``float``; not ``bool`` or ``complex``),
* the variables ``q`` (joint position), ``dq`` (joint velocity),
  ``t`` (absolute time) and ``tau`` (time since fault onset),
* the constants ``pi`` and ``e``,
* unary ``+`` / ``-`` and binary ``+ - * / **``,
* calls with positional arguments only: ``sin cos tan exp log sqrt abs tanh
  atan sign`` (one argument) and ``min max atan2`` (two arguments).

Anything else raises :class:`ExpressionError` with a one-line message, as do
numeric constants beyond the float range (``1e999``), texts longer than
``MAX_LENGTH`` characters, nesting deeper than ``MAX_DEPTH`` and programs
needing more than ``STACK_SIZE`` stack slots.  Python's syntax warnings are
not shown.

A parsed :class:`Program` (components/expr_parse.py) is a flat postfix
program that the numba function :func:`evaluate_program`
(components/expr_eval.py) runs; :meth:`Program.evaluate` is an independent
pure Python evaluator of the same expression.  Both follow IEEE 754 / C99
instead of raising: ``x/0`` is ``+-inf`` (``nan`` for ``0/0``), ``sqrt`` and ``log``
of negative numbers are ``nan``, ``log(0)`` is ``-inf``, overflow gives
``+-inf`` and ``(-8)**(1/3)`` is ``nan``.  ``min``/``max`` return ``nan`` if
either argument is ``nan``; ``sign`` returns -1, 0, 1 or ``nan``.
"""
# read by compiled code: the opcodes and evaluate_program, re-exported for components/faults.py
from __future__ import annotations

from dftc.components.expr_eval import evaluate_program
from dftc.components.expr_parse import (  # noqa: F401  (the opcodes: every (opcode, argument) pair of Program.code)
    MAX_DEPTH, MAX_LENGTH, OP_ABS, OP_ADD, OP_ATAN, OP_ATAN2, OP_CONST, OP_COS, OP_DIV, OP_DQ, OP_EXP, OP_LOG,
    OP_MAX, OP_MIN, OP_MUL, OP_NEG, OP_POW, OP_Q, OP_SIGN, OP_SIN, OP_SQRT, OP_SUB, OP_T, OP_TAN, OP_TANH,
    OP_TAU, STACK_SIZE, ExpressionError, Program, pack, parse,
)

__all__ = ["ExpressionError", "Program", "parse", "pack", "evaluate_program",
           "MAX_LENGTH", "MAX_DEPTH", "STACK_SIZE"]
