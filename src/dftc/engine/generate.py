"""The compiled loop for the registered components: dispatch written out, then the loop compiled.

The loop's functions (engine/loop.py, joint.py, components/faults.py) call three
dispatchers by name: ``observe``/``observe_update`` and ``control`` (a module's observer and
controller by its code) and ``fault_torque`` (a fault by its kind). For the registered set, this
module writes their source, one branch per component with the component's blocks as constant
slices (engine/layout.py), and recompiles the loop's functions over them. A user component is
thus inlined into the same loop as the built-ins, not called back per step.

The compiled loop is cached on disk under a name that carries the registry's key
(registry.key()), so that every registered set keeps its own compiled code.
"""
from __future__ import annotations

# read by compiled code: the dispatch it writes is inlined into the loop

import types
from dataclasses import dataclass

import numpy as np
from numba import njit

from dftc.components import registry
from dftc.engine.probe import allocates as _allocates
from dftc.engine.layout import Layout

_SIG = "(p, x, s, m, b, kf, kg, kpo, kpc, Ts)"


@dataclass(frozen=True)
class Loops:
    """The compiled functions for one registered set, and its module layout."""

    key: str
    layout: Layout
    run_loop: object
    joint_step: object
    joint_step_packed: object
    sensed_torques: object
    add_fault_torques: object
    source: str


def _slices(lay: Layout, c) -> str:
    p0, p1 = lay.params[c.kind, c.name]
    s0, s1 = lay.states[c.kind, c.name]
    return (f"p[{p0}:{p1}], x[{s0}:{s1}], x[{lay.weight_offset(c.kind, c.name)}:"
            f"{lay.weight_end(c.kind, c.name)}]")


def dispatch_source(lay: Layout, faults) -> tuple[str, dict]:
    """The dispatchers' source and the names it reads (each component's step functions)."""
    names = {"np": np}
    obs = [c for c in lay.components if c.kind == "observer"]
    ctrl = [c for c in lay.components if c.kind == "controller"]

    def fn(c, which):
        key = f"{c.kind}_{c.name}_{which}"
        names[key] = getattr(c, which)
        return key

    # each observer runs where it is selected and where another selected one runs it beside itself;
    # each is written out once (an observer runs beside only ones registered before it)
    runs = {c.name: [i] for i, c in enumerate(obs)}
    for i, c in enumerate(obs):
        for other in c.beside:
            runs[other].append(i)

    def when(c):
        return " or ".join(f"code == {i}" for i in sorted(runs[c.name]))

    lines = [f"def observe(code, {_SIG[1:]}:", "    out = np.nan"]
    for i, c in enumerate(obs):
        lines.append(f"    if {when(c)}:")
        if runs[c.name] == [i]:
            lines.append(f"        out = {fn(c, 'step')}({_slices(lay, c)}, s, m, b, Ts)")
            continue
        lines.append(f"        v = {fn(c, 'step')}({_slices(lay, c)}, s, m, b, Ts)")
        lines.append(f"        if code == {i}:")
        lines.append("            out = v")
    lines.append("    return out")
    lines.append("")
    lines.append("def observe_update(code, p, x, s, m, b, u, kf, kg, kpo, kpc, Ts):")
    updates = [c for c in obs if c.update is not None]
    for c in updates:
        lines.append(f"    if {when(c)}:")
        lines.append(f"        {fn(c, 'update')}({_slices(lay, c)}, s, m, b, u, Ts)")
    if not updates:
        lines.append("    pass")
    lines.append("")
    lines.append(f"def control(code, {_SIG[1:]}:")
    for i, c in enumerate(ctrl):
        lines.append(f"    {'if' if i == 0 else 'elif'} code == {i}:")
        lines.append(f"        return {fn(c, 'step')}({_slices(lay, c)}, s, m, b, Ts)")
    lines.append("    return np.nan")
    lines.append("")
    lines.append("def fault_torque(kind, p, x, k, prog, t, s, q, dq, tau):")
    for i, c in enumerate(faults):
        lines.append(f"    {'if' if i == 0 else 'elif'} kind == {i}:")
        lines.append(f"        return {fn(c, 'step')}(p, x, k, prog, t, s, q, dq, tau)")
    lines.append("    return np.nan")
    return "\n".join(lines) + "\n", names


def recompile(dispatcher, replace: dict, tag: str | None, **override):
    """A copy of a numba function whose globals named in ``replace`` are swapped; cached under
    ``<qualname>_<tag>`` when ``tag`` is given (else not cached: it is inlined into one that is).
    With NUMBA_DISABLE_JIT the copy is the plain Python function."""
    py = getattr(dispatcher, "py_func", dispatcher)
    g = dict(py.__globals__)
    g.update(replace)
    f = types.FunctionType(py.__code__, g, py.__name__, py.__defaults__, py.__closure__)
    f.__qualname__ = py.__qualname__ + (f"_{tag}" if tag else "")
    f.__module__ = py.__module__
    f.__doc__ = py.__doc__
    if not hasattr(dispatcher, "targetoptions"):
        return f
    options = {k: v for k, v in dispatcher.targetoptions.items() if k not in ("nopython", "boundscheck")}
    options["cache"] = tag is not None
    options.update(override)
    return njit(**options)(f)


_made: dict[str, Loops] = {}


def loops() -> Loops:
    """The compiled loop for the components registered now (made once per registered set)."""
    key = registry.key()
    if key in _made:
        return _made[key]
    from dftc.components import faults as faults_mod
    from dftc.engine import joint, loop
    modular = registry.components("observer") + registry.components("controller")
    # the built-ins first, so that their columns (engine/layout.py names) do not move
    lay = Layout.of([c for c in modular if c.builtin] + [c for c in modular if not c.builtin])
    src, names = dispatch_source(lay, registry.components("fault"))
    space = dict(names)
    exec(compile(src, f"<dftc dispatch {key}>", "exec"), space)   # our own generated text, no input
    inline = {"inline": "always"}
    d = {n: njit(**inline)(space[n]) for n in ("observe", "observe_update", "control")}
    d["fault_torque"] = njit(space["fault_torque"])     # called from every RK4 stage: compiled once
    add = recompile(faults_mod.add_fault_torques, {"fault_torque": d["fault_torque"]}, None)
    deriv = recompile(loop._derivative, {"add_fault_torques": add}, None)
    sensed = recompile(loop.sensed_torques, {"_derivative": deriv}, key)
    truth = recompile(loop.true_fault_torques, {"add_fault_torques": add}, key)
    step = recompile(joint.joint_step, {"observe": d["observe"], "observe_update": d["observe_update"],
                                          "control": d["control"]}, key)
    # without numba's reference counting (about twice as fast) unless a component step needs it; every
    # user step is typed alone first, so that one that does not compile is refused in seconds
    counted = any([_allocates(c) for c in modular + registry.components("fault")])
    packed = recompile(joint.joint_step_packed, {"joint_step": step}, key, _nrt=counted)
    run = recompile(loop.run_loop, {"joint_step": step, "_derivative": deriv, "sensed_torques": sensed,
                                    "true_fault_torques": truth}, key, _nrt=counted)
    run = recompile(loop.run_borrowed, {"run_loop": run}, key)
    made = Loops(key, lay, run, step, packed, sensed, add, src)
    _made[key] = made
    return made


def specialize(dispatcher):
    """Compile a numba function of one's own over the registered components.

    Parameters
    ----------
    dispatcher : numba function
        An ``@njit`` function that calls ``joint_step``, ``run_loop``,
        ``sensed_torques`` or ``add_fault_torques`` by those names.

    Returns
    -------
    numba function
        The same code calling the versions compiled for the components registered now.
    """
    made = loops()
    names = {"joint_step": made.joint_step, "run_loop": made.run_loop,
             "add_fault_torques": made.add_fault_torques, "sensed_torques": made.sensed_torques}
    g = dispatcher.py_func.__globals__
    return recompile(dispatcher, {k: v for k, v in names.items() if k in g}, made.key)
