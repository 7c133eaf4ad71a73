"""A campaign's runs: the grid (or the seeded random samples), each run's scenario, the chunks.

Grid order (run ids 0..N-1): base, controller, regime, observer, gains, preset, the dotted-path axes in
file order, seed, then the fault: kind, magnitude, joint, onset. An axis that does not apply to a
run collapses (the regime of a baseline controller, the magnitude of a kind without one, the
joint of ``none``; ``base`` keeps the base scenario's faults), so no two runs are the same run.

Random mode draws each of ``samples`` runs independently: axis k of run r is
noise.uniform(sampler_seed, r, k, S_SAMPLER, 0) mapped to a list entry, an integer of [from, to],
or a value of [low, high] (uniform, or uniform in log for loguniform). A run's axes depend on
(sampler_seed, r) alone, not on the other runs.

A dotted-path axis into one component's own table (components.<name>.*, baselines.<name>.*) crosses
only the runs of that controller or observer; the others take it once, null.

A run's calibration group is its axes without the fault axes: the runs of one group share the
fault-free runs that set their detection thresholds. Chunks pack whole groups, in order, up to
``chunk_size`` runs (a larger group is split into near-equal parts).
"""
from __future__ import annotations

import math

from dftc.engine import noise
from dftc.studies.regimes import variant
from dftc.io.schema import ScenarioError, show
from dftc.studies.campaign.model import FAULT_AXES, MAGNITUDE, Axis, Campaign
from dftc.studies.tuned_gains import tuned_changes

S_SAMPLER = 201
OUTER = ("controller", "regime", "observer", "gains", "preset", "seed")   # the standard axes but the fault's
CHECKED_VALUES = 200       # values of one axis that check_runs builds a scenario for


def _base_controller(sc) -> str:
    ct = sc.controller
    if ct["kind"] == "dftc":
        return "dftc" if ct["compensate"] else "dftc_nocomp"
    return ct["kind"]


def variants_run(c) -> list[tuple[str, str, str]]:
    """Every (arm, controller, observer level) the campaign runs: its axes, or each base's own."""
    out = []
    for base in c.bases:
        sc = c.scenarios[base]
        ctrls = c.axes["controller"].grid() if "controller" in c.axes else (_base_controller(sc),)
        levels = c.axes["observer"].grid() if "observer" in c.axes else (sc.observer["level"],)
        out += [(sc.name, ctrl, level) for ctrl in ctrls for level in levels]
    return out


def _first_fault(sc) -> tuple[int | None, float | None]:
    if not sc.faults:
        return None, None
    f = min(sc.faults, key=lambda f: (f["onset"], f["joint"]))
    return int(f["joint"]), float(f["onset"])


def _joints(c: Campaign, base: str) -> tuple:
    a = c.axes.get("fault_joint", Axis("all"))
    n = c.scenarios[base].n_joints
    return tuple(range(1, n + 1)) if a.kind == "all" else a.grid()


def _onsets(c: Campaign, base: str) -> tuple:
    if "fault_onset" in c.axes:
        return c.axes["fault_onset"].grid()
    return (_first_fault(c.scenarios[base])[1],)


def _fault_variants(c: Campaign, base: str) -> list[tuple]:
    """(kind, magnitude, joint, onset) of the grid, for one base."""
    kinds = c.axes["fault_kind"].grid() if "fault_kind" in c.axes else ("base",)
    out = []
    for kind in kinds:
        if kind == "base":
            out.append(("base", None, *_first_fault(c.scenarios[base])))
            continue
        mags = c.axes["fault_magnitude"][kind].grid() if kind in MAGNITUDE else (None,)
        joints = (None,) if kind == "none" else _joints(c, base)
        for m in mags:
            for j in joints:
                for o in _onsets(c, base):
                    out.append((kind, m, j, o))
    return out


def _value(c: Campaign, base: str, name: str):
    """The value a run takes where the campaign has no axis ``name``."""
    sc = c.scenarios[base]
    return {"controller": _base_controller(sc), "observer": sc.observer["level"], "regime": sc.controller["regime"],
            "gains": "file", "preset": sc.preset, "seed": sc.seed}[name]


def owner(path: str) -> tuple[str, str] | None:
    """(kind, name) of the controller or observer whose own table holds ``path`` (components.<name>.*,
    baselines.<name>.*); None for a field every run reads."""
    from dftc.components import registry
    for kind in ("controller", "observer"):
        for comp in registry.components(kind):
            if comp.table not in ("controller", "observer") and (path + ".").startswith(comp.table + "."):
                return kind, comp.name
    return None


def applies(path: str, d: dict) -> bool:
    """Whether a run (its axes ``d``) uses the dotted path: a component's own field only where the run
    runs that component."""
    own = owner(path)
    if own is None:
        return True
    kind, name = own
    if kind == "controller":
        return d["controller"] == name
    return d["observer"] == name


def _outer(c: Campaign, base: str) -> list[dict]:
    """Every combination of the non-fault axes of one base, in grid order."""
    combos = [{"base": base}]

    def extend(name, values):
        nonlocal combos
        combos = [{**d, name: v} for d in combos for v in values]

    extend("controller", c.axes["controller"].grid() if "controller" in c.axes else (_value(c, base, "controller"),))
    regimes = c.axes["regime"].grid() if "regime" in c.axes else (_value(c, base, "regime"),)
    combos = [{**d, "regime": r} for d in combos
              for r in (regimes if d["controller"].startswith("dftc") else (None,))]
    for name in ("observer", "gains", "preset"):
        extend(name, c.axes[name].grid() if name in c.axes else (_value(c, base, name),))
    for p in c.paths:           # a component's own field: only for the runs of that component, else null
        combos = [{**d, p: v} for d in combos for v in (c.axes[p].grid() if applies(p, d) else (None,))]
    extend("seed", c.axes["seed"].grid() if "seed" in c.axes else (_value(c, base, "seed"),))
    return combos


def count(c: Campaign) -> int:
    """How many runs the campaign has (computed without listing them)."""
    if c.mode == "random":
        return c.samples
    total = 0
    for base in c.bases:
        ctrl = c.axes["controller"].grid() if "controller" in c.axes else (_value(c, base, "controller"),)
        levels = c.axes["observer"].grid() if "observer" in c.axes else (_value(c, base, "observer"),)
        nreg = c.axes["regime"].size() if "regime" in c.axes else 1
        outer = 0
        for x in ctrl:
            for level in levels:
                d = {"controller": x, "observer": level}
                outer += (nreg if x.startswith("dftc") else 1) * math.prod(
                    c.axes[p].size() for p in c.paths if applies(p, d))
        for name in ("gains", "preset", "seed"):
            outer *= c.axes[name].size() if name in c.axes else 1
        total += outer * len(_fault_variants(c, base))
    return total


def _axes_row(d: dict, fault: tuple) -> dict:
    kind, m, j, o = fault
    return {**d, "fault_kind": kind, "fault_joint": j, "fault_magnitude": m, "fault_onset": o}


def grid(c: Campaign) -> list[dict]:
    out = []
    for base in c.bases:
        faults = _fault_variants(c, base)
        for d in _outer(c, base):
            out.extend(_axes_row(d, f) for f in faults)
    return out


def _draw(c: Campaign, run_id: int, k: int, a: Axis):
    u = float(noise.uniform(c.sampler_seed, run_id, k, S_SAMPLER, 0))
    if a.kind == "list":
        return a.values[min(int(u * len(a.values)), len(a.values) - 1)]
    if a.kind == "from":
        return a.lo + min(int(u * (a.hi - a.lo + 1)), a.hi - a.lo)
    if a.kind == "uniform":
        return a.lo + u * (a.hi - a.lo)
    return math.exp(math.log(a.lo) + u * (math.log(a.hi) - math.log(a.lo)))


def sample(c: Campaign, run_id: int) -> dict:
    """The axes of run ``run_id`` of a random campaign."""
    k = iter(range(10_000))
    base = _draw(c, run_id, next(k), Axis("list", c.bases))
    d = {"base": base}
    for name in ("controller", "regime", "observer", "preset"):
        d[name] = _draw(c, run_id, next(k), c.axes[name]) if name in c.axes else _value(c, base, name)
    if not d["controller"].startswith("dftc"):
        d["regime"] = None
    for p in c.paths:
        d[p] = _draw(c, run_id, next(k), c.axes[p])
        if not applies(p, d):
            d[p] = None
    d["seed"] = _draw(c, run_id, next(k), c.axes["seed"]) if "seed" in c.axes else _value(c, base, "seed")
    kind = _draw(c, run_id, next(k), c.axes["fault_kind"]) if "fault_kind" in c.axes else "base"
    mk, jk, ok = next(k), next(k), next(k)
    # drawn last, so that a campaign without the axis draws what it drew before there was one
    d["gains"] = _draw(c, run_id, next(k), c.axes["gains"]) if "gains" in c.axes else "file"
    if kind == "base":
        return _axes_row(d, ("base", None, *_first_fault(c.scenarios[base])))
    m = _draw(c, run_id, mk, c.axes["fault_magnitude"][kind]) if kind in MAGNITUDE else None
    j = None if kind == "none" else _draw(c, run_id, jk, Axis("list", _joints(c, base)))
    o = _draw(c, run_id, ok, c.axes["fault_onset"]) if "fault_onset" in c.axes else _onsets(c, base)[0]
    return _axes_row(d, (kind, m, j, o))


def runs(c: Campaign) -> list[dict]:
    """Every run's axes, in run-id order."""
    return grid(c) if c.mode == "grid" else [sample(c, r) for r in range(c.samples)]


# ----------------------------------------------------------------------------- scenarios

def fault_of(c: Campaign, axes: dict) -> list[dict] | None:
    """The run's [[faults]] (None: the base scenario's own)."""
    kind = axes["fault_kind"]
    if kind == "base":
        return None
    if kind == "none":
        return []
    f = {"joint": axes["fault_joint"], "onset": axes["fault_onset"], "kind": kind,
         **c.fault_parameters.get(kind, {})}
    if kind in MAGNITUDE:
        f[MAGNITUDE[kind]] = axes["fault_magnitude"]
    return [f]


def run_name(c: Campaign, run_id: int) -> str:
    return f"{c.name}__run{run_id}"


def scenario_of(c: Campaign, axes: dict, run_id: int):
    """The run's scenario: the base, its controller variant, [set], seed, preset, fault, dotted axes."""
    base = c.scenarios[axes["base"]]
    ctrl = axes["controller"]
    regime = axes["regime"] if ctrl.startswith("dftc") else base.controller["regime"]
    sc = variant(base, ctrl, regime, axes["observer"])
    changes = {**c.set, "name": run_name(c, run_id), "seed": axes["seed"], "preset": axes["preset"]}
    if axes.get("gains") == "tuned":      # the tuned file's gains over [set]'s (a dotted axis still wins)
        changes.update(tuned_changes(base.name, ctrl, axes["observer"], c.tuned))
    faults = fault_of(c, axes)
    if faults is not None:
        changes["faults"] = faults
    for p in c.paths:
        if axes.get(p) is not None:        # null: a component's field in a run of another component
            changes[p] = axes[p]
    return sc.replace(changes)


def recovery_from(c: Campaign, axes: dict) -> float:
    """Where recovery is judged from: the fault's onset (``none``: fault_onset, else 0) + recovery.time."""
    onset = axes["fault_onset"]
    return (0.0 if onset is None else float(onset)) + c.recovery["time"]


def calibration_key(axes: dict) -> tuple:
    return tuple((k, v) for k, v in axes.items() if k not in FAULT_AXES)


def chunks(c: Campaign, rows: list[dict]) -> list[list[int]]:
    """Run ids of each chunk: whole calibration groups packed in order, up to chunk_size runs."""
    order = range(len(rows))
    if c.mode == "random":
        order = sorted(order, key=lambda r: (c.bases.index(rows[r]["base"]), repr(calibration_key(rows[r])), r))
    groups: list[list[int]] = []
    last = None
    for r in order:
        key = calibration_key(rows[r])
        if key != last:
            groups.append([])
            last = key
        groups[-1].append(r)
    out, cur, size = [], [], c.chunk_size
    for g in groups:
        if cur and (len(cur) + len(g) > size or rows[cur[0]]["base"] != rows[g[0]]["base"]):
            out.append(cur)
            cur = []
        if len(g) > size:
            parts = -(-len(g) // size)
            step = len(g) / parts
            out.extend(g[round(i * step):round((i + 1) * step)] for i in range(parts))
        else:
            cur = cur + g
    if cur:
        out.append(cur)
    return out


# ----------------------------------------------------------------------------- checks

def _spread(values: tuple) -> tuple:
    if len(values) <= CHECKED_VALUES:
        return values
    step = (len(values) - 1) / (CHECKED_VALUES - 1)
    return tuple(values[round(i * step)] for i in range(CHECKED_VALUES))


def _checked(a: Axis) -> tuple:
    return _spread(a.grid()) if a.kind in ("list", "from") else (a.lo, a.hi)


def check_runs(c: Campaign) -> None:
    """Build a scenario for every value of every axis (one axis at a time, the others at their first
    value), on every base, so that a value no run can take is refused before anything runs."""
    for path in c.paths:                  # a component's own field: some run must run that component
        own = owner(path)
        if own is None:
            continue
        kind, name = own
        used = c.axes[kind].grid() if kind in c.axes else [_value(c, b, kind) for b in c.bases]
        if name not in used:
            raise ScenarioError(f"axes.{path}: no run runs {kind} {name!r} (axes.{kind}), so the axis would "
                                "change nothing")
    for base in c.bases:
        sc0 = c.scenarios[base]
        kinds = c.axes["fault_kind"].grid() if "fault_kind" in c.axes else ("base",)
        joints = _joints(c, base)
        onsets = _checked(c.axes["fault_onset"]) if "fault_onset" in c.axes else _onsets(c, base)
        for j in joints:
            if j > sc0.n_joints:
                raise ScenarioError(f"axes.fault_joint: {j} is not a joint of {base} ({sc0.n_joints} joints)")
        if any(k not in ("base", "none") for k in kinds) and onsets[0] is None:
            raise ScenarioError(f"axes.fault_onset: required ({base} has no fault to take the onset from)")
        first = {"base": base, **{k: _checked(c.axes[k])[0] if k in c.axes else _value(c, base, k) for k in OUTER},
                 **{p: _checked(c.axes[p])[0] for p in c.paths}}
        trials = []
        for name in (*OUTER, *c.paths):
            if name in c.axes:
                trials += [(name, v, {**first, name: v}) for v in _checked(c.axes[name])]
        for kind in kinds:
            if kind == "base":
                trials.append(("fault_kind", kind, {**first, "fault": ("base", None, *_first_fault(sc0))}))
                continue
            mags = _checked(c.axes["fault_magnitude"][kind]) if kind in MAGNITUDE else (None,)
            js = (None,) if kind == "none" else _spread(joints)
            trials += [(f"fault_magnitude.{kind}", m, {**first, "fault": (kind, m, js[0], onsets[0])}) for m in mags]
            trials += [("fault_joint", j, {**first, "fault": (kind, mags[0], j, onsets[0])}) for j in js]
            trials += [("fault_onset", o, {**first, "fault": (kind, mags[0], js[0], o)}) for o in onsets]
        k0 = kinds[0]
        fault0 = (("base", None, *_first_fault(sc0)) if k0 == "base" else
                  (k0, _checked(c.axes["fault_magnitude"][k0])[0] if k0 in MAGNITUDE else None,
                   None if k0 == "none" else joints[0], onsets[0]))
        # first the axes' first values one by one onto the base and [set]: a problem names its axis
        partial = {"base": base, **{k: _value(c, base, k) for k in OUTER}}
        quiet = ("none", None, None, onsets[0] if onsets[0] is not None else 0.0)
        steps = [("set", "(every run)", {**partial, "fault": quiet})]
        for name in (*OUTER, *c.paths):
            if name in c.axes:
                partial = {**partial, name: first[name]}
                steps.append((name, first[name], {**partial, "fault": quiet}))
        steps.append(("fault_kind", k0, {**partial, "fault": fault0}))
        for name, value, d in [*steps, *trials]:
            fault = d.pop("fault", fault0)
            axes = _axes_row(d, fault)
            if not axes["controller"].startswith("dftc"):
                axes["regime"] = None
            try:
                sc = scenario_of(c, axes, 0)
            except ScenarioError as exc:
                where = f"set {value}" if name == "set" else f"axes.{name} = {show(value)}"
                raise ScenarioError(f"{where} on {base}: {exc}") from None
            end = sc.simulation["duration"]
            if not recovery_from(c, axes) < end:
                raise ScenarioError(f"recovery.time: the fault onset {axes['fault_onset']} s + "
                                    f"{c.recovery['time']:g} s is not before the end of the run ({end:g} s on {base})")
