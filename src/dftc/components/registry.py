"""Which components a scenario may name: the built-ins, then what is registered.

A component is registered from Python (``dftc.register(component)``), from a plugin module that
does so when imported (``dftc --plugin my_module ...``, the ``DFTC_PLUGINS`` variable, or
``load_plugin``), or by an installed package through the entry-point group ``dftc.components``
(each entry point names a Component, a list of them, or a module that registers its own). A
scenario only chooses among registered names: nothing in a scenario file makes dftc import or run
code. The compiled loop serves exactly the registered set; registering more compiles it again
(engine/generate.py), with its own disk cache.
"""
from __future__ import annotations

# read by compiled code: the order of registration is the components' codes

import hashlib
import importlib
import importlib.util
import inspect
import os
import sys
from contextlib import contextmanager
from importlib.metadata import entry_points
from pathlib import Path

from dftc.components import centralized, dsmo, dual_loop, fault_library, pid, smc, torque_sensor
from dftc.components.declare import KINDS, Component, DeclarationError, short

ENTRY_POINTS = "dftc.components"
BUILTIN = (dsmo.COMPONENT, torque_sensor.COMPONENT, centralized.MODEL_BASED, centralized.MOMENTUM, centralized.TRUTH,
           dual_loop.COMPONENT, pid.COMPONENT, centralized.COMPUTED_TORQUE, smc.COMPONENT,
           *fault_library.COMPONENTS)

_registry: dict[str, dict[str, Component]] = {k: {} for k in KINDS}
_plugins: list[str] = []            # plugin modules loaded in this process, in order (campaign workers replay them)
_loose: dict = {}                   # components registered from Python, not by a plugin
_by_plugin: dict = {}               # what each loaded plugin registered
_loading = False                    # a plugin is being imported
_entry_points_loaded = False


def _registered(c) -> bool:
    """``c`` is a Component registered already, as itself."""
    return (isinstance(c, Component) and isinstance(c.kind, str) and isinstance(c.name, str)
            and _registry.get(c.kind, {}).get(c.name) is c)     # a name of another type: check() refuses it


def _add(c: Component, replace: bool = False) -> Component:
    if not isinstance(c, Component):
        raise DeclarationError(f"register: expected a dftc.Component, got {type(c).__name__} {short(c)}")
    c.check()
    have = _registry[c.kind].get(c.name)
    at = f"{c.origin}: " if c.origin else ""
    if have is not None and have is not c:
        if have.builtin:
            raise DeclarationError(f"{at}{c.kind} {c.name!r} is a built-in {c.kind}'s name; pick another (built-in "
                                   f"{c.kind}s: {', '.join(n for n, o in _registry[c.kind].items() if o.builtin)})")
        if not replace:
            raise DeclarationError(f"{at}{c.kind} {c.name!r} is registered already (declared at {have.origin}; "
                                   "register(..., replace=True) replaces it)")
    for b in c.beside:
        if b not in _registry["observer"]:
            raise DeclarationError(f"{at}observer {c.name!r}: runs beside {b!r}, which is not a registered observer "
                                   f"(registered: {', '.join(_registry['observer'])})")
    _registry[c.kind][c.name] = c
    return c


for _c in BUILTIN:
    _add(_c)


def register(*components: Component, replace: bool = False) -> None:
    """Make components selectable by name in scenarios.

    Parameters
    ----------
    *components : Component
        Declarations (components/declare.py); each is checked first.
    replace : bool
        Swap a user component already registered under the same kind and name (a built-in
        is never replaced).

    Raises
    ------
    DeclarationError
        A declaration is inconsistent, or its name is taken.
    """
    for c in components:
        _add(c, replace)
        if not _loading:               # a plugin's own registrations travel as the plugin
            _loose[c.kind, c.name] = c


def unregister(kind: str, name: str) -> None:
    """Remove a registered user component.

    Parameters
    ----------
    kind : str
        ``"observer"``, ``"controller"`` or ``"fault"``.
    name : str
        Its name; a built-in cannot be removed.
    """
    c = _registry[kind].get(name)
    if c is None or c.builtin:
        raise DeclarationError(f"{kind} {name!r}: not a registered user component")
    if any(name in o.beside for o in _registry["observer"].values()) and kind == "observer":
        raise DeclarationError(f"observer {name!r}: another observer runs beside it")
    del _registry[kind][name]
    _loose.pop((kind, name), None)


def portable() -> tuple:
    """What another process needs to register the same components: the plugins loaded here and the
    components registered from Python (sent by value, e.g. to campaign workers)."""
    return tuple(_plugins), tuple(_loose.values())


def restore(state: tuple) -> None:
    """Register in this process what ``portable()`` described in another."""
    load_environment()
    plugin_refs, loose = state
    for ref in plugin_refs:
        load_plugin(ref)
    for c in loose:
        have = _registry[c.kind].get(c.name)
        if have is None or (not have.builtin and have is not c):
            register(c, replace=True)


def load_plugin(ref: str) -> tuple[Component, ...]:
    """Import a plugin and register the components it lists.

    Parameters
    ----------
    ref : str
        A module name (``my_package.components``) or the path of a ``.py`` file. The module
        registers its components when imported, or lists them in ``COMPONENTS``. Loading the
        same plugin twice does nothing.

    Returns
    -------
    tuple of Component
        What it registered (a plugin that registers nothing is refused).

    Raises
    ------
    DeclarationError
        The file or module cannot be found or imported, registers nothing, or a declaration
        is refused; nothing of the plugin stays registered then.
    """
    global _loading
    if ref in _plugins:
        return _by_plugin[ref]
    saved = {k: dict(v) for k, v in _registry.items()}
    try:
        _loading = True
        try:
            module = _import_plugin(ref)
        finally:
            _loading = False
        listed = getattr(module, "COMPONENTS", None)
        if listed is not None:
            _add_listed(listed, f"--plugin {ref}: COMPONENTS")
        mine = tuple(c for k in KINDS for n, c in _registry[k].items() if saved[k].get(n) is not c
                     or any(c is o for o in listed or ()))
        if not mine:
            hint = ("it defines COMPONENT but no COMPONENTS: add COMPONENTS = [COMPONENT]"
                    if listed is None and hasattr(module, "COMPONENT") else
                    "COMPONENTS is empty" if listed is not None else "it has no COMPONENTS list and calls no dftc.register")
            raise DeclarationError(f"--plugin {ref}: registers no component ({hint})")
    except BaseException:
        for k, v in saved.items():
            _registry[k].clear()
            _registry[k].update(v)
        raise
    _plugins.append(ref)
    _by_plugin[ref] = mine
    return mine


def _add_listed(listed, what: str) -> None:
    """Register a plugin's or an entry point's list of components, refusing what is no Component."""
    if not isinstance(listed, (list, tuple)):
        raise DeclarationError(f"{what} is a list of dftc.Component, got {type(listed).__name__} {short(listed)}")
    for i, c in enumerate(listed):
        if not isinstance(c, Component):
            raise DeclarationError(f"{what}[{i}] is {type(c).__name__} {short(c)}, not a dftc.Component")
        if not _registered(c):
            _add(c)


def _import_plugin(ref: str):
    if ref.endswith(".py"):
        path = Path(ref).resolve()
        if not path.is_file():
            raise DeclarationError(f"--plugin: no such file {ref}")
        name = "dftc_plugin_" + hashlib.sha256(str(path).encode()).hexdigest()[:12]
        if name in sys.modules:
            module = sys.modules[name]
        else:
            spec = importlib.util.spec_from_file_location(name, path)
            module = importlib.util.module_from_spec(spec)
            sys.modules[name] = module
            try:
                spec.loader.exec_module(module)
            except DeclarationError:
                del sys.modules[name]
                raise
            except Exception as e:            # the plugin's own error, in one line, at its line
                del sys.modules[name]
                raise DeclarationError(f"--plugin {_failed_at(e, str(path), ref)}: {type(e).__name__}: "
                                       f"{getattr(e, 'msg', None) if isinstance(e, SyntaxError) else e}") from None
    else:
        try:
            module = importlib.import_module(ref)
        except DeclarationError:
            raise
        except Exception as e:
            raise DeclarationError(f"--plugin: cannot import {ref}: {type(e).__name__}: {e}") from None
    return module


def _failed_at(e: Exception, path: str, ref: str) -> str:
    """``ref:line`` of the plugin's line that raised ``e`` (its last frame in the file), or ``ref``."""
    line = e.lineno if isinstance(e, SyntaxError) and e.filename == path else None
    tb = e.__traceback__
    while tb is not None:
        if tb.tb_frame.f_code.co_filename == path:
            line = tb.tb_lineno
        tb = tb.tb_next
    return ref if line is None else f"{ref}:{line}"


def plugins() -> tuple[str, ...]:
    return tuple(_plugins)


def load_environment() -> None:
    """Load the installed entry points and the plugins named in DFTC_PLUGINS (os.pathsep-separated), once."""
    global _entry_points_loaded
    if _entry_points_loaded:
        return
    _entry_points_loaded = True
    for ep in entry_points(group=ENTRY_POINTS):
        obj = ep.load()
        items = obj if isinstance(obj, (list, tuple)) else getattr(obj, "COMPONENTS", [obj]) \
            if inspect.ismodule(obj) else [obj]
        _add_listed(items, f"entry point {ep.name} ({ep.value})")
    for ref in filter(None, os.environ.get("DFTC_PLUGINS", "").split(os.pathsep)):
        load_plugin(ref)


def names(kind: str) -> tuple[str, ...]:
    """The registered names of a kind, built-ins first, in the order of their codes."""
    load_environment()
    return tuple(_registry[kind])


def get(kind: str, name: str) -> Component:
    """The registered component of a kind and name."""
    load_environment()
    return _registry[kind][name]


def components(kind: str | None = None) -> list[Component]:
    """Every registered component (of ``kind``), built-ins first, in registration order."""
    load_environment()
    return [c for k in (KINDS if kind is None else (kind,)) for c in _registry[k].values()]


def code(kind: str, name: str) -> int:
    """The number the compiled loop knows a component by: its place among the kind's."""
    return names(kind).index(name)


def _source_of(fn) -> bytes:
    fn = getattr(fn, "py_func", fn)
    f = inspect.getsourcefile(fn) or ""
    try:
        return Path(f).read_bytes()
    except OSError:
        return fn.__code__.co_code


def key(builtin_only: bool = False) -> str:
    """A hash of what the compiled loop depends on in the registry: every user component's
    declaration and the source of the files that define its steps (the built-ins are covered by
    the engine's cache folder, dftc/_cache.py); ``builtin_only``: of the built-ins' declarations
    alone (the loop that calls user components through slots). Computed once per registered set."""
    load_environment()
    state = tuple((k, tuple(v.items())) for k, v in _registry.items())   # the objects: held, compared by identity
    if (state, builtin_only) not in _keys:
        _keys[state, builtin_only] = _key(builtin_only)
    return _keys[state, builtin_only]


_keys: dict = {}


def _key(builtin_only: bool = False) -> str:
    h = hashlib.sha256()
    for c in components():
        if builtin_only and not c.builtin:
            continue
        h.update(f"{c.kind}:{c.name}:{c.columns}:{c.states}:{c.weights}:{c.beside}:{c.acts_on}:"
                 f"{c.centre}:{c.needs_torque_sensor}:{c.records}:{c.initial}".encode())
        if not c.builtin:
            for fn in (c.step, c.update):
                if fn is not None:
                    h.update(_source_of(fn))
    return h.hexdigest()[:12]


@contextmanager
def isolated():
    """Registrations inside the block are undone at its end (the built-ins stay): for tests and
    for trying a component without keeping it."""
    load_environment()
    saved = ({k: dict(v) for k, v in _registry.items()}, list(_plugins), dict(_loose))
    try:
        yield
    finally:
        for k, v in saved[0].items():
            _registry[k].clear()
            _registry[k].update(v)
        _plugins[:] = saved[1]
        _loose.clear()
        _loose.update(saved[2])
