"""The compiled stack machine that runs a parsed fault expression (:func:`evaluate_program`).

The program comes from :func:`dftc.components.expr_parse.parse` / ``pack``; its
stack is ``STACK_SIZE`` doubles on the native call stack when compiled (no heap
allocation), a numpy array in plain Python (``NUMBA_DISABLE_JIT=1``).  Results
follow IEEE 754 / C99 (``error_model="numpy"``): nothing raises.
"""
from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import config, njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from dftc.components.expr_parse import (
    OP_ABS, OP_ADD, OP_ATAN, OP_ATAN2, OP_CONST, OP_COS, OP_DIV, OP_DQ, OP_EXP, OP_LOG, OP_MIN, OP_MUL,
    OP_NEG, OP_Q, OP_SIN, OP_SQRT, OP_SUB, OP_T, OP_TAN, OP_TANH, OP_TAU, STACK_SIZE,
)

__all__ = ["evaluate_program"]


@intrinsic
def _stack_buffer(typingctx):
    """Pointer to ``STACK_SIZE`` doubles on the native stack of the function that calls it
    (the code is emitted in the caller's frame: no heap allocation, no reference counting)."""
    def codegen(context, builder, signature, args):
        return cgutils.alloca_once(builder, ir.DoubleType(), size=STACK_SIZE)
    return types.CPointer(types.float64)(), codegen


def _new_stack():
    """The VM's stack in plain Python (NUMBA_DISABLE_JIT=1): a numpy array."""
    return np.empty(STACK_SIZE)


# what evaluate_program indexes as its stack: compiled, a pointer into its own frame
_stack = _new_stack if config.DISABLE_JIT else _stack_buffer


@njit(cache=True, error_model="numpy")
def evaluate_program(code, consts, code_start, code_end, const_start, q, dq, t, tau):
    """Run the program ``code[code_start:code_end]`` whose constants start at
    ``consts[const_start]``; returns a float (IEEE results, never raises).

    ``code`` must come from :func:`parse` / :func:`pack`: the stack height is
    checked there, not here.
    """
    stack = _stack()
    sp = 0
    for i in range(code_start, code_end, 2):
        op = code[i]
        if op <= OP_TAU:
            if op == OP_CONST:
                x = consts[const_start + code[i + 1]]
            elif op == OP_Q:
                x = q
            elif op == OP_DQ:
                x = dq
            elif op == OP_T:
                x = t
            else:
                x = tau
            stack[sp] = x
            sp += 1
        elif op < OP_MIN:
            x = stack[sp - 1]
            if op >= OP_SIN:
                if op == OP_SIN:
                    x = math.sin(x)
                elif op == OP_COS:
                    x = math.cos(x)
                elif op == OP_TAN:
                    x = math.tan(x)
                elif op == OP_EXP:
                    x = math.exp(x)
                elif op == OP_LOG:
                    x = math.log(x)
                elif op == OP_SQRT:
                    x = math.sqrt(x)
                elif op == OP_ABS:
                    x = abs(x)
                elif op == OP_TANH:
                    x = math.tanh(x)
                elif op == OP_ATAN:
                    x = math.atan(x)
                elif x == x and x != 0.0:  # OP_SIGN
                    x = 1.0 if x > 0.0 else -1.0
                stack[sp - 1] = x
            elif op == OP_NEG:
                stack[sp - 1] = -x
            else:
                sp -= 1
                a = stack[sp - 1]
                if op == OP_ADD:
                    a = a + x
                elif op == OP_SUB:
                    a = a - x
                elif op == OP_MUL:
                    a = a * x
                elif op == OP_DIV:
                    a = a / x
                else:
                    a = a ** x
                stack[sp - 1] = a
        else:
            sp -= 1
            b = stack[sp]
            a = stack[sp - 1]
            if op == OP_ATAN2:
                a = math.atan2(a, b)
            elif a != a or b != b:
                a = math.nan
            elif op == OP_MIN:
                a = a if a <= b else b
            else:
                a = a if a >= b else b
            stack[sp - 1] = a
    return stack[0]
