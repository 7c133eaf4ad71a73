"""The compiled loop for the registered components: dispatch written out, then the loop compiled.

The loop's functions (engine/loop.py, joint.py, components/faults.py) call three
dispatchers by name: ``observe``/``observe_update`` and ``control`` (a module's observer and
controller by its code) and ``fault_torque`` (a fault by its kind). This module writes their
source, one branch per built-in component with the component's blocks as constant slices
(engine/layout.py), and recompiles the loop's functions over them.

User components are called through the loop's slots (engine/slots.py): each user step is compiled
alone, and the loop, compiled once for the built-ins, is cached on disk under a name that carries
the built-ins' key (registry.key(builtin_only=True)), whatever the user components. Where more user
components of a kind are registered than the loop has slots, they are inlined into a loop compiled
for that set, cached under the whole registry's key (registry.key()).
"""
from __future__ import annotations

# read by compiled code: the dispatch it writes is inlined into the loop

import types
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from dftc.components import registry
from dftc.engine.probe import allocates as _allocates
from dftc.engine.layout import Layout
from dftc.engine import slots as S
from dftc.engine.slots import SLOTS

_SIG = "(p, x, s, m, b, kf, kg, kpo, kpc, Ts)"


@dataclass(frozen=True)
class Loops:
    """The compiled functions for one registered set, its module layout and its user components' slots."""

    key: str
    layout: Layout
    run_loop: object
    joint_step: object
    joint_step_packed: object
    sensed_torques: object
    add_fault_torques: object
    source: str
    slotted: bool             # the user components are called through slots (engine/slots.py)
    observers: tuple          # every registered observer, in code order
    functions: np.ndarray     # the slots' addresses: observe, update, control, SLOTS each (Slots.functions)
    fault_slots: np.ndarray   # the user faults' (SLOTS,)
    per_sizes: dict = field(default_factory=dict, repr=False, compare=False)

    def slots(self, sizes: dict) -> S.Slots:
        """The run's Slots for networks of ``sizes`` (the user components' blocks in the rows)."""
        key = tuple(sorted(sizes.items()))
        if key not in self.per_sizes:
            n = len(self.observers)
            width = n if not self.slotted else n - len(self._users("observer")) + S.SLOTS
            runs = np.zeros((width, width), dtype=np.int64)
            index = {c.name: i for i, c in enumerate(self.observers)}
            for i, c in enumerate(self.observers):
                runs[i, i] = 1
                for other in c.beside:
                    runs[i, index[other]] = 1
            blocks = np.zeros((2 * S.SLOTS, S.BLOCK), dtype=np.int64)
            if self.slotted:
                for row0, kind in ((0, "observer"), (S.SLOTS, "controller")):
                    for j, c in enumerate(self._users(kind)):
                        blocks[row0 + j] = self.layout.blocks(kind, c.name, sizes)
            self.per_sizes[key] = S.Slots(blocks, runs, int(self.layout.weight_start), self.functions)
        return self.per_sizes[key]

    def _users(self, kind: str) -> list:
        return [c for c in self.layout.components if c.kind == kind and not c.builtin]



def _slices(lay: Layout, c, ws: str | None = None) -> str:
    p0, p1 = lay.params[c.kind, c.name]
    s0, s1 = lay.states[c.kind, c.name]
    return (f"p[{p0}:{p1}], x[{s0}:{s1}], x[{lay.weight_offset(c.kind, c.name, ws)}:"
            f"{lay.weight_end(c.kind, c.name, ws)}]")


def _slot_slices(row: int) -> str:
    """A slot's blocks, read from the run's Slots.blocks row."""
    return ", ".join(f"{a}[sl.blocks[{row}, {2 * k}]:sl.blocks[{row}, {2 * k + 1}]]"
                     for k, a in enumerate(("p", "x", "x")))


def dispatch_source(lay: Layout, faults, slotted: bool = False) -> tuple[str, dict]:
    """The dispatchers' source and the names it reads (each component's step functions). With
    ``slotted``, ``lay`` and ``faults`` hold the built-ins only: the user components are called
    through the run's slots (engine/slots.py), and which observers run at a code is the run's data."""
    names = {"np": np, "call_step": S.call_step, "call_update": S.call_update, "call_fault": S.call_fault,
             "step_at": S.step_at, "update_at": S.update_at, "fault_at": S.fault_at}
    obs = [c for c in lay.components if c.kind == "observer"]
    ctrl = [c for c in lay.components if c.kind == "controller"]
    ws = "sl.weight_start" if slotted else None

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

    def when(c, i):
        if slotted:
            return f"sl.runs[code, {i}] != 0"
        return " or ".join(f"code == {k}" for k in sorted(runs[c.name]))

    def alone(c, i):
        return not slotted and runs[c.name] == [i]

    def slot_call(form, at, row):         # a user step at Slots.functions[at] on its blocks (Slots.blocks[row])
        return f"call_{form}({form}_at(sl.functions[{at}]), {_slot_slices(row)}, s, m, b"

    lines = [f"def observe(code, {_SIG[1:-1]}, sl):", "    out = np.nan"]
    for i, c in enumerate(obs):
        lines.append(f"    if {when(c, i)}:")
        if alone(c, i):
            lines.append(f"        out = {fn(c, 'step')}({_slices(lay, c, ws)}, s, m, b, Ts)")
            continue
        lines.append(f"        v = {fn(c, 'step')}({_slices(lay, c, ws)}, s, m, b, Ts)")
        lines.append(f"        if code == {i}:")
        lines.append("            out = v")
    if slotted:
        for j in range(SLOTS):
            lines.append(f"    if sl.runs[code, {len(obs) + j}] != 0:")
            lines.append(f"        v = {slot_call('step', S.OBSERVE + j, j)}, Ts)")
            lines.append(f"        if code == {len(obs) + j}:")
            lines.append("            out = v")
    lines.append("    return out")
    lines.append("")
    lines.append("def observe_update(code, p, x, s, m, b, u, kf, kg, kpo, kpc, Ts, sl):")
    lines.append("    failed = 0.0")
    updates = [(i, c) for i, c in enumerate(obs) if c.update is not None]
    for i, c in updates:
        lines.append(f"    if {when(c, i)}:")
        lines.append(f"        {fn(c, 'update')}({_slices(lay, c, ws)}, s, m, b, u, Ts)")
    if slotted:                 # a user observer without an update: its address is NONE
        for j in range(SLOTS):
            lines.append(f"    if sl.runs[code, {len(obs) + j}] != 0 and sl.functions[{S.UPDATE + j}] != {S.NONE}:")
            lines.append(f"        failed += {slot_call('update', S.UPDATE + j, j)}, u, Ts)")
    lines.append("    return failed")
    lines.append("")
    lines.append(f"def control(code, {_SIG[1:-1]}, sl):")
    for i, c in enumerate(ctrl):
        lines.append(f"    {'if' if i == 0 else 'elif'} code == {i}:")
        lines.append(f"        return {fn(c, 'step')}({_slices(lay, c, ws)}, s, m, b, Ts)")
    if slotted:
        for j in range(SLOTS):
            lines.append(f"    elif code == {len(ctrl) + j}:")
            lines.append(f"        return {slot_call('step', S.CONTROL + j, SLOTS + j)}, Ts)")
    lines.append("    return np.nan")
    lines.append("")
    lines.append("def fault_torque(kind, p, x, k, prog, t, s, q, dq, tau, slots):")
    for i, c in enumerate(faults):
        lines.append(f"    {'if' if i == 0 else 'elif'} kind == {i}:")
        lines.append(f"        return {fn(c, 'step')}(p, x, k, prog, t, s, q, dq, tau)")
    if slotted:
        for j in range(SLOTS):
            lines.append(f"    elif kind == {len(faults) + j}:")
            lines.append(f"        return call_fault(fault_at(slots[{j}]), "
                         "p, x, k, prog, t, s, q, dq, tau)")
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


def _slotted(kinds: dict) -> bool:
    """Whether every user component fits the cached loop's slots (else one is compiled for them)."""
    return all(sum(1 for c in cs if not c.builtin) <= S.SLOTS for cs in kinds.values())


def loops() -> Loops:
    """The compiled loop for the components registered now (made once per registered set)."""
    key = registry.key()
    if key in _made:
        return _made[key]
    from dftc.components import faults as faults_mod
    from dftc.engine import joint, loop
    kinds = {k: registry.components(k) for k in ("observer", "controller", "fault")}
    modular = kinds["observer"] + kinds["controller"]
    # the built-ins first, so that their columns (engine/layout.py names) do not move
    lay = Layout.of([c for c in modular if c.builtin] + [c for c in modular if not c.builtin])
    # every user step is typed alone first, so that one that does not compile is refused in seconds;
    # the probe also says whether it allocates (numba's reference counting)
    counted = any([_allocates(c) for c in modular + kinds["fault"]])
    slotted = _slotted(kinds)
    if slotted:       # one loop for every set of user components: cached under the built-ins' key
        src, names = dispatch_source(Layout.of([c for c in modular if c.builtin]),
                                     [c for c in kinds["fault"] if c.builtin], slotted=True)
        tag, counted = "s" + registry.key(builtin_only=True), False
    else:
        src, names = dispatch_source(lay, kinds["fault"])
        tag = key
    space = dict(names)
    exec(compile(src, f"<dftc dispatch {tag}>", "exec"), space)   # our own generated text, no input
    inline = {"inline": "always"}
    d = {n: njit(**inline)(space[n]) for n in ("observe", "observe_update", "control")}
    d["fault_torque"] = njit(space["fault_torque"])     # called from every RK4 stage: compiled once
    add = recompile(faults_mod.add_fault_torques, {"fault_torque": d["fault_torque"]}, None)
    deriv = recompile(loop._derivative, {"add_fault_torques": add}, None)
    sensed = recompile(loop.sensed_torques, {"_derivative": deriv}, tag)
    truth = recompile(loop.true_fault_torques, {"add_fault_torques": add}, tag)
    step = recompile(joint.joint_step, {"observe": d["observe"], "observe_update": d["observe_update"],
                                          "control": d["control"]}, tag)
    # without numba's reference counting (about twice as fast) unless an inlined component step needs it
    packed = recompile(joint.joint_step_packed, {"joint_step": step}, tag, _nrt=counted)
    run = recompile(loop.run_loop, {"joint_step": step, "_derivative": deriv, "sensed_torques": sensed,
                                    "true_fault_torques": truth}, tag, _nrt=counted)
    run = recompile(loop.run_borrowed, {"run_loop": run}, tag)
    users = {k: [c for c in cs if not c.builtin and slotted] for k, cs in kinds.items()}   # inlined otherwise
    functions = np.array(S.filled([S.slot(c, "step") for c in users["observer"]])
                         + S.filled([S.slot(c, "update") for c in users["observer"]])
                         + S.filled([S.slot(c, "step") for c in users["controller"]]), dtype=np.int64)
    faults = np.array(S.filled([S.slot(c, "step") for c in users["fault"]]), dtype=np.int64)
    made = Loops(key, lay, run, step, packed, sensed, add, src, slotted, tuple(kinds["observer"]), functions, faults)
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
