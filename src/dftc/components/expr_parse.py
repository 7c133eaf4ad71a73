"""The fault expression language: the whitelist parser and the postfix program encoding.

The text is parsed with :func:`ast.parse` and checked against a strict
whitelist; it is never executed (the language is described in
:mod:`dftc.components.expr`).  :func:`parse` compiles the checked tree into a
:class:`Program`: a flat postfix program of ``(opcode, argument)`` pairs that
the compiled stack machine of :mod:`dftc.components.expr_eval` runs, and
:func:`pack` concatenates programs for one compiled loop.
:meth:`Program.evaluate` is an independent pure Python evaluator of the same
tree, with the same IEEE 754 / C99 results.
"""
# read by compiled code: the opcode numbers and STACK_SIZE (components/expr_eval.py)
from __future__ import annotations

import ast
import math
import warnings
from dataclasses import dataclass, field

import numpy as np

__all__ = ["ExpressionError", "Program", "parse", "pack", "MAX_LENGTH", "MAX_DEPTH", "STACK_SIZE"]

MAX_LENGTH = 500
MAX_DEPTH = 50
STACK_SIZE = 32

# Opcodes; every instruction is an (opcode, argument) pair in ``Program.code``.
OP_CONST, OP_Q, OP_DQ, OP_T, OP_TAU = 0, 1, 2, 3, 4
OP_NEG, OP_ADD, OP_SUB, OP_MUL, OP_DIV, OP_POW = 5, 6, 7, 8, 9, 10
OP_SIN, OP_COS, OP_TAN, OP_EXP, OP_LOG, OP_SQRT = 11, 12, 13, 14, 15, 16
OP_ABS, OP_TANH, OP_ATAN, OP_SIGN = 17, 18, 19, 20
OP_MIN, OP_MAX, OP_ATAN2 = 21, 22, 23

_VARIABLES = {"q": OP_Q, "dq": OP_DQ, "t": OP_T, "tau": OP_TAU}
_CONSTANTS = {"pi": math.pi, "e": math.e}
_FUNCS1 = {"sin": OP_SIN, "cos": OP_COS, "tan": OP_TAN, "exp": OP_EXP,
           "log": OP_LOG, "sqrt": OP_SQRT, "abs": OP_ABS, "tanh": OP_TANH,
           "atan": OP_ATAN, "sign": OP_SIGN}
_FUNCS2 = {"min": OP_MIN, "max": OP_MAX, "atan2": OP_ATAN2}
_BINOPS = {ast.Add: OP_ADD, ast.Sub: OP_SUB, ast.Mult: OP_MUL,
           ast.Div: OP_DIV, ast.Pow: OP_POW}

_ALLOWED_NAMES = "q, dq, t, tau, pi, e"
_ALLOWED_FUNCS = ", ".join(_FUNCS1) + " (1 argument); " + ", ".join(_FUNCS2) + " (2 arguments)"
_ALLOWED_OPS = "unary + -, binary + - * / **"


class ExpressionError(ValueError):
    """An expression text is not in the allowed whitelist."""

    def __init__(self, message: str):
        super().__init__(" ".join(str(message).split()))  # always one line


def _token(node: ast.AST, text: str) -> str:
    """Short one-line rendering of the source of ``node``."""
    src = ast.get_source_segment(text, node) or type(node).__name__
    src = " ".join(src.split())
    return repr(src if len(src) <= 40 else src[:37] + "...")


# --------------------------------------------------------------------------
# Compiler: validated AST -> postfix code
# --------------------------------------------------------------------------

class _Compiler:
    def __init__(self, text: str):
        self.text = text
        self.code: list[int] = []
        self.consts: list[float] = []

    def emit(self, op: int, arg: int = 0) -> None:
        self.code += (op, arg)

    def const(self, value: float) -> None:
        self.emit(OP_CONST, len(self.consts))
        self.consts.append(value)

    def visit(self, node: ast.AST, depth: int) -> None:
        if depth > MAX_DEPTH:
            raise ExpressionError(f"expression nested deeper than {MAX_DEPTH} levels")
        tok = _token(node, self.text)
        if isinstance(node, ast.Constant):
            if type(node.value) not in (int, float):
                raise ExpressionError(
                    f"constant {tok} is not allowed (allowed: int or float numbers)")
            try:
                value = float(node.value)
            except OverflowError:
                value = math.inf
            if not math.isfinite(value):  # e.g. 1e999, or an integer beyond the float range
                raise ExpressionError(f"numeric constant {tok} is too large (allowed: finite numbers)")
            self.const(value)
        elif isinstance(node, ast.Name):
            if node.id in _VARIABLES:
                self.emit(_VARIABLES[node.id])
            elif node.id in _CONSTANTS:
                self.const(_CONSTANTS[node.id])
            elif node.id in _FUNCS1 or node.id in _FUNCS2:
                raise ExpressionError(f"function {node.id!r} must be called, e.g. {node.id}(q)")
            else:
                raise ExpressionError(f"unknown name {node.id!r} (allowed: {_ALLOWED_NAMES})")
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.UAdd, ast.USub)):
            self.visit(node.operand, depth + 1)
            if isinstance(node.op, ast.USub):
                self.emit(OP_NEG)
        elif isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            self.visit(node.left, depth + 1)
            self.visit(node.right, depth + 1)
            self.emit(_BINOPS[type(node.op)])
        elif isinstance(node, ast.Call):
            self.call(node, depth, tok)
        elif isinstance(node, (ast.UnaryOp, ast.BinOp)):
            raise ExpressionError(
                f"operator {type(node.op).__name__} in {tok} is not allowed (allowed: {_ALLOWED_OPS})")
        else:
            raise ExpressionError(
                f"{type(node).__name__} {tok} is not allowed (allowed: numbers, "
                f"{_ALLOWED_NAMES}, {_ALLOWED_OPS}, function calls)")

    def call(self, node: ast.Call, depth: int, tok: str) -> None:
        name = node.func.id if isinstance(node.func, ast.Name) else None
        if name not in _FUNCS1 and name not in _FUNCS2:
            shown = repr(name) if name else _token(node.func, self.text)
            raise ExpressionError(f"unknown function {shown} (allowed: {_ALLOWED_FUNCS})")
        if node.keywords:
            raise ExpressionError(f"keyword arguments in {tok} are not allowed (positional only)")
        nargs = 1 if name in _FUNCS1 else 2
        if len(node.args) != nargs or any(isinstance(a, ast.Starred) for a in node.args):
            raise ExpressionError(
                f"{name}() takes exactly {nargs} positional argument{'s' * (nargs > 1)}, "
                f"got {len(node.args)} in {tok}")
        for arg in node.args:
            self.visit(arg, depth + 1)
        self.emit(_FUNCS1.get(name) if nargs == 1 else _FUNCS2[name])


def _stack_depth(code: list[int]) -> int:
    """Maximum stack height reached by a postfix program."""
    height = peak = 0
    for op in code[::2]:
        if op <= OP_TAU:
            height += 1
        elif op in (OP_ADD, OP_SUB, OP_MUL, OP_DIV, OP_POW, OP_MIN, OP_MAX, OP_ATAN2):
            height -= 1
        peak = max(peak, height)
    return peak


def parse(text: str) -> Program:
    """Validate ``text`` and compile it into a :class:`Program`."""
    if not isinstance(text, str):
        raise ExpressionError(f"expression must be a string, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"expression is {len(text)} characters long (allowed: at most {MAX_LENGTH})")
    if not text.strip():
        raise ExpressionError("empty expression (expected e.g. '10*sin(2*q)*dq' or '8')")
    try:
        with warnings.catch_warnings():  # e.g. "invalid decimal literal": the whitelist decides, silently
            warnings.simplefilter("ignore")
            tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        where = f" at column {exc.offset}" if exc.offset else ""
        raise ExpressionError(f"invalid syntax in {text!r}{where}: {exc.msg}") from None
    except (ValueError, RecursionError, MemoryError) as exc:  # e.g. null bytes, deep nesting
        raise ExpressionError(f"cannot parse {text!r}: {exc}") from None
    comp = _Compiler(text.strip())
    comp.visit(tree.body, 1)
    max_stack = _stack_depth(comp.code)
    if max_stack > STACK_SIZE:
        raise ExpressionError(f"expression needs {max_stack} stack slots (allowed: at most {STACK_SIZE})")
    code = np.array(comp.code, dtype=np.int64)
    consts = np.array(comp.consts, dtype=np.float64)
    code.flags.writeable = consts.flags.writeable = False
    return Program(text, code, consts, max_stack, tree.body)


# --------------------------------------------------------------------------
# Program and pure-Python reference evaluator
# --------------------------------------------------------------------------

def _odd_integer(y: float) -> bool:
    return math.isfinite(y) and y == math.floor(y) and math.fmod(y, 2.0) != 0.0


def _div(a: float, b: float) -> float:
    try:
        return a / b
    except ZeroDivisionError:
        if a == 0.0 or math.isnan(a):
            return math.nan
        return math.copysign(math.inf, a) * math.copysign(1.0, b)


def _pow(a: float, b: float) -> float:
    try:
        return math.pow(a, b)
    except OverflowError:
        return -math.inf if a < 0.0 and _odd_integer(b) else math.inf
    except ValueError:  # 0 ** negative, or negative ** non-integer
        if a == 0.0:
            return -math.inf if math.copysign(1.0, a) < 0.0 and _odd_integer(b) else math.inf
        return math.nan


def _unary(f):
    def g(x: float) -> float:
        try:
            return f(x)
        except ValueError:  # e.g. sqrt(-1), sin(inf)
            return math.nan
        except OverflowError:  # exp(1000)
            return math.inf
    return g


def _log(x: float) -> float:
    if x == 0.0:
        return -math.inf
    return math.nan if x < 0.0 or math.isnan(x) else math.log(x)


def _sign(x: float) -> float:
    return x if x == 0.0 or math.isnan(x) else math.copysign(1.0, x)


def _min(a: float, b: float) -> float:
    return math.nan if math.isnan(a) or math.isnan(b) else (a if a <= b else b)


def _max(a: float, b: float) -> float:
    return math.nan if math.isnan(a) or math.isnan(b) else (a if a >= b else b)


_PY_FUNCS = {
    "sin": _unary(math.sin), "cos": _unary(math.cos), "tan": _unary(math.tan),
    "exp": _unary(math.exp), "log": _log, "sqrt": _unary(math.sqrt),
    "abs": math.fabs, "tanh": math.tanh, "atan": math.atan, "sign": _sign,
    "min": _min, "max": _max, "atan2": math.atan2,
}
_PY_BINOPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b,
              ast.Mult: lambda a, b: a * b, ast.Div: _div, ast.Pow: _pow}


def _py_eval(node: ast.AST, env: dict[str, float]) -> float:
    """Evaluate an AST node already validated by :func:`parse`."""
    if isinstance(node, ast.Constant):
        return float(node.value)
    if isinstance(node, ast.Name):
        return env[node.id]
    if isinstance(node, ast.UnaryOp):
        x = _py_eval(node.operand, env)
        return -x if isinstance(node.op, ast.USub) else x
    if isinstance(node, ast.BinOp):
        return _PY_BINOPS[type(node.op)](_py_eval(node.left, env), _py_eval(node.right, env))
    if isinstance(node, ast.Call):
        return _PY_FUNCS[node.func.id](*(_py_eval(a, env) for a in node.args))
    raise ExpressionError(f"cannot evaluate {type(node).__name__}")  # unreachable after parse


@dataclass(frozen=True, eq=False)
class Program:
    """A compiled expression.

    ``code`` is a flat int64 array of ``(opcode, argument)`` pairs in postfix
    order; ``OP_CONST`` takes an index into ``consts``.  Programs compare and
    hash by ``text``.
    """

    text: str
    code: np.ndarray
    consts: np.ndarray
    max_stack: int
    tree: ast.AST = field(repr=False)

    def evaluate(self, q: float, dq: float, t: float, tau: float) -> float:
        """Evaluate in pure Python (reference implementation, not the VM)."""
        env = {"q": float(q), "dq": float(dq), "t": float(t), "tau": float(tau), **_CONSTANTS}
        return _py_eval(self.tree, env)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Program) and other.text == self.text

    def __hash__(self) -> int:
        return hash(self.text)


def pack(programs: list[Program]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Concatenate programs for one compiled loop.

    Returns ``(code_all, consts_all, offsets, const_offsets)``; program ``i``
    is ``evaluate_program(code_all, consts_all, offsets[i], offsets[i+1],
    const_offsets[i], q, dq, t, tau)``.
    """
    code_lens = [len(p.code) for p in programs]
    const_lens = [len(p.consts) for p in programs]
    offsets = np.zeros(len(programs) + 1, dtype=np.int64)
    const_offsets = np.zeros(len(programs) + 1, dtype=np.int64)
    np.cumsum(code_lens, out=offsets[1:])
    np.cumsum(const_lens, out=const_offsets[1:])
    code_all = np.concatenate([p.code for p in programs] + [np.empty(0, np.int64)])
    consts_all = np.concatenate([p.consts for p in programs] + [np.empty(0, np.float64)])
    return code_all, consts_all, offsets, const_offsets
