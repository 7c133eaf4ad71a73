"""User components called through slots: the loop is compiled once, a user's step alone.

The compiled loop holds SLOTS places per kind (observer, controller, fault) that it calls through
numba's first-class function type: a pointer to the step compiled on its own, on the exact types
the loop hands it. A new or edited user component then costs the compile of its step (about a
second) instead of the loop's (minutes on 2 cores), and the loop's cache holds for every set of
user components. A place no component takes holds address NONE and is never called. More user
components of a kind than SLOTS are inlined into a loop compiled for them (engine/generate.py).

Which observers run at a sample (one selected, and those it runs beside itself) and where each
user component's blocks lie in its module's rows are data of the run (``Slots.runs`` and
``Slots.blocks``), so the loop's code does not depend on them.
"""
from __future__ import annotations

# read by compiled code: the slots' types are the loop's argument types

from collections import namedtuple

import numpy as np
from numba import carray, njit, typeof
from numba.core import cgutils, config, types
from numba.extending import intrinsic

from dftc.components.signals import Bases, JointSignals

SLOTS = 4          # user components of each kind the cached loop calls through a slot
BLOCK = 6          # a slot's blocks: parameters, states, weights (start, end) in the module's rows

# what the modules' dispatch reads (engine/generate.py): the user components' blocks (2 SLOTS, BLOCK),
# which observer runs at which code (codes x codes: runs[code, i] = 1 where observer i runs when
# observer ``code`` is selected), where the built-ins' RBF weights start in the state row, and the
# addresses of the observers' steps, their updates and the controllers' steps (3 SLOTS, int64).
# Addresses, not numba's function objects: those are typed anew at every call from Python (a
# third of a millisecond for JointModule.step), where arrays of integers are not.
Slots = namedtuple("Slots", ("blocks", "runs", "weight_start", "functions"))
OBSERVE, UPDATE, CONTROL = 0, SLOTS, 2 * SLOTS      # where each kind's addresses start in Slots.functions
NONE = 0           # the address of a place no component takes, and of an observer's missing update

_ROW = typeof(np.zeros(2))
_F, _I = types.float64, types.int64
_PF, _PI = types.CPointer(types.float64), types.CPointer(types.int64)
_SIGNALS = typeof(JointSignals(*[0.0] * len(JointSignals._fields)))
# a slot's arguments: each array as its data pointer and its shape (numba passes an array by value
# as a record of seven words, which made a call through a pointer ten times dearer than the step);
# the records of floats as they are. The step sees the arrays again (``carray``), as the loop's types.
_ROW_ARGS = (_PF, _I)
_BASES_ARGS = (*_ROW_ARGS * 3, _PF, _I, _I, *_ROW_ARGS * 2, _PF, _I, _I, *_ROW_ARGS)
_MODULE_ARGS = (*_ROW_ARGS * 3, _SIGNALS, *_ROW_ARGS, *_BASES_ARGS)
_PROG_ARGS = (_PI, _I, _PF, _I, _PI, _I, _PF, _I, _PI, _I, _PI, _I)


def step_types(kind: str, which: str) -> tuple:
    """The types the loop hands a step (engine/joint.py, components/faults.py): what the probe compiles
    a user step on (engine/probe.py) and what a slot's wrapper rebuilds."""
    if kind == "fault":          # (p, x, k, prog, t, s, q, dq, tau) as faults.add_fault_torques calls it
        ints = typeof(np.zeros(1, np.int64))
        return (_ROW, _ROW, _I, types.Tuple((ints, _ROW, ints, _ROW, ints, ints)), _F, _F, _F, _F, _F)
    # as engine/joint.py bases_of builds it: the p networks' centres are (K, inputs), the rest rows
    bases = typeof(Bases(*[np.zeros((2, 1)) if f in ("cpo", "cpc") else np.zeros(2) for f in Bases._fields]))
    return (_ROW, _ROW, _ROW, _SIGNALS, _ROW, bases) + ((_F,) if which == "step" else (_F, _F))


def signature(kind: str, which: str):
    """The numba signature of a slot (pointers and shapes for the arrays)."""
    if kind == "fault":
        return _F(*_ROW_ARGS * 2, _I, *_PROG_ARGS, _F, _F, _F, _F, _F)
    return _F(*_MODULE_ARGS, _F) if which == "step" else _F(*_MODULE_ARGS, _F, _F)


@intrinsic
def _ptr(typingctx, a):
    """The data pointer of array ``a``."""
    def codegen(context, builder, sig, args):
        return context.make_array(sig.args[0])(context, builder, value=args[0]).data
    return types.CPointer(a.dtype)(a), codegen


def _function_at(sig):
    """An intrinsic: the function of signature ``sig`` at an address (an int64 of ``slot``)."""
    fnty = types.FunctionType(sig)

    @intrinsic
    def at(typingctx, address):
        if not isinstance(address, types.Integer):
            return None

        def codegen(context, builder, signature, args):
            f = cgutils.create_struct_proxy(fnty)(context, builder)
            f.c_addr = builder.inttoptr(args[0], cgutils.voidptr_t)
            f.py_addr = cgutils.get_null_value(cgutils.voidptr_t)
            f.jit_addr = cgutils.get_null_value(cgutils.voidptr_t)
            return f._getvalue()
        return fnty(address), codegen
    return at


def _call_step(fn, p, x, w, s, m, b, Ts):
    return fn(_ptr(p), p.shape[0], _ptr(x), x.shape[0], _ptr(w), w.shape[0], s, _ptr(m), m.shape[0],
              _ptr(b.sig_f), b.sig_f.shape[0], _ptr(b.sig_g), b.sig_g.shape[0], _ptr(b.sig_po), b.sig_po.shape[0],
              _ptr(b.cpo), b.cpo.shape[0], b.cpo.shape[1], _ptr(b.bpo), b.bpo.shape[0],
              _ptr(b.sig_pc), b.sig_pc.shape[0], _ptr(b.cpc), b.cpc.shape[0], b.cpc.shape[1], _ptr(b.bpc),
              b.bpc.shape[0], Ts)


def _call_update(fn, p, x, w, s, m, b, u, Ts):
    return fn(_ptr(p), p.shape[0], _ptr(x), x.shape[0], _ptr(w), w.shape[0], s, _ptr(m), m.shape[0],
              _ptr(b.sig_f), b.sig_f.shape[0], _ptr(b.sig_g), b.sig_g.shape[0], _ptr(b.sig_po), b.sig_po.shape[0],
              _ptr(b.cpo), b.cpo.shape[0], b.cpo.shape[1], _ptr(b.bpo), b.bpo.shape[0],
              _ptr(b.sig_pc), b.sig_pc.shape[0], _ptr(b.cpc), b.cpc.shape[0], b.cpc.shape[1], _ptr(b.bpc),
              b.bpc.shape[0], u, Ts)


def _call_fault(fn, p, x, k, prog, t, s, q, dq, tau):
    a, v, c, n, co, ko = prog
    return fn(_ptr(p), p.shape[0], _ptr(x), x.shape[0], k, _ptr(a), a.shape[0], _ptr(v), v.shape[0], _ptr(c),
              c.shape[0], _ptr(n), n.shape[0], _ptr(co), co.shape[0], _ptr(ko), ko.shape[0], t, s, q, dq, tau)


def _direct(fn, *args):
    return fn(*args)


def _direct_update(fn, *args):
    fn(*args)
    return 0.0


_PYTHON: list = [None]      # uncompiled: the functions themselves, which an "address" indexes from 1


def _python_at(address):
    return _PYTHON[int(address)]


# what the dispatch calls a slot through (engine/generate.py): the function at an address, then the
# call; uncompiled, the user's own function
if config.DISABLE_JIT:
    call_step, call_update, call_fault = _direct, _direct_update, _direct
    step_at = update_at = fault_at = _python_at
else:
    call_step, call_update, call_fault = (njit(inline="always")(f) for f in (_call_step, _call_update, _call_fault))
    step_at, update_at, fault_at = (_function_at(signature(k, w)) for k, w in
                                    (("observer", "step"), ("observer", "update"), ("fault", "step")))

# a slot's own side: the arrays rebuilt from their pointers and shapes, then the step. A step that
# raises returns NaN (an update: NaN instead of 0), which stops the run where it happened
# (engine/loop.py: a command or an estimate that is not a number), as an error cannot leave a
# function called through a pointer
_MODULE_PARAMS = ("pp, np_, xp, nx, wp, nw, s, mp, nm, f0, nf0, g0, ng0, po0, npo0, cpo0, rpo, kpo, bpo0, nbpo, "
                  "pc0, npc0, cpc0, rpc, kpc, bpc0, nbpc")
_MODULE_ARRAYS = ("carray(pp, np_), carray(xp, nx), carray(wp, nw), s, carray(mp, nm), "
                  "Bases(carray(f0, nf0), carray(g0, ng0), carray(po0, npo0), carray(cpo0, (rpo, kpo)), "
                  "carray(bpo0, nbpo), carray(pc0, npc0), carray(cpc0, (rpc, kpc)), carray(bpc0, nbpc))")
_FAULT_PARAMS = "pp, np_, xp, nx, k, a0, na, v0, nv, c0, nc, n0, nn, co0, nco, ko0, nko, t, s, q, dq, tau"
_FAULT_ARRAYS = ("carray(pp, np_), carray(xp, nx), k, (carray(a0, na), carray(v0, nv), carray(c0, nc), "
                 "carray(n0, nn), carray(co0, nco), carray(ko0, nko)), t, s, q, dq, tau")
# per form: the slot's parameters, the step's arguments, the step's own (``inner``) and its body
_TEMPLATES = {
    "step": (f"{_MODULE_PARAMS}, Ts", f"{_MODULE_ARRAYS}, Ts", "p, x, w, s, m, b, Ts",
             "return float(fn(p, x, w, s, m, b, Ts))"),
    "update": (f"{_MODULE_PARAMS}, u, Ts", f"{_MODULE_ARRAYS}, u, Ts", "p, x, w, s, m, b, u, Ts",
               "fn(p, x, w, s, m, b, u, Ts)\n    return 0.0"),
    "fault": (_FAULT_PARAMS, _FAULT_ARRAYS, "p, x, k, prog, t, s, q, dq, tau",
              "return float(fn(p, x, k, prog, t, s, q, dq, tau))"),
}


def _wrapper(fn, kind: str, which: str):
    """``fn`` behind its slot's signature: the arrays rebuilt, its return a float (0 for an update), NaN
    where it raised. The step runs in a function of its own (``inner``): numba's try does not catch
    what a step inlined into the try's own function raises."""
    params, arrays, args, body = _TEMPLATES["fault" if kind == "fault" else which]
    space = {"fn": fn, "carray": carray, "Bases": Bases, "np": np}
    exec(f"def inner({args}):\n    {body}\n", space)    # our own text: no input
    space["inner"] = njit(error_model="numpy", nogil=True)(space["inner"])
    exec(f"def slot({params}):\n    out = np.nan\n    try:\n        out = inner({arrays})\n"
         "    except Exception:\n        out = np.nan\n    return out\n", space)
    return space["slot"]


_made: dict = {}


def slot(component, which: str) -> int:
    """The address of a user component's step (or update) compiled behind its slot, NONE where it has
    no update. The compiled code lives as long as this process (held here)."""
    fn = getattr(component, which)
    if fn is None:
        return NONE
    key = (id(component), id(fn), which)
    if key not in _made:
        if config.DISABLE_JIT:
            _PYTHON.append(getattr(fn, "py_func", fn))
            address = len(_PYTHON) - 1
        else:
            from numba.experimental.function_type import _get_wrapper_address
            sig = signature(component.kind, which)
            compiled = njit(sig, error_model="numpy", nogil=True)(_wrapper(fn, component.kind, which))
            address = _get_wrapper_address(compiled, sig)
            fn = compiled
        _made[key] = (component, fn, address)      # the component and the compiled code: kept alive
    return _made[key][2]


def filled(made: list) -> list:
    """SLOTS addresses: ``made``, then NONE for the places no component takes (never called)."""
    return list(made) + [NONE] * (SLOTS - len(made))
