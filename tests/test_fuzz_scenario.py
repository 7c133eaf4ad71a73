"""Property-based tests of the scenario schema through the command line (conftest.check_outcome).

Inputs are mutations of every shipped scenario (values of the wrong type anywhere, huge and
non-finite numbers, deep nesting, unknown and missing keys, duplicated entries, and the
documented limits: short durations, late onsets, many joints, faults and terms, huge record
buffers), random documents written from scratch, and damaged bytes. Most go through
``dftc validate``; short runs (<= 0.02 s) go through ``dftc run`` on every kind of arm, alone and
as a batch. Where the strategy knows the input is bad, only exit 2 naming that field passes.
"""
from __future__ import annotations

import copy
import math
import re
import tempfile
import tomllib
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

import dftc
from dftc.components.expr import OP_DQ, OP_Q, OP_T, OP_TAU, ExpressionError, parse

from conftest import (FUZZ, RawToml, budget, check_outcome, expression_strategies, run_cli, toml_text)

SCENARIO_DIR = Path(dftc.__file__).parent / "scenarios"
BASES = {p.stem: tomllib.loads(p.read_text(encoding="utf-8")) for p in sorted(SCENARIO_DIR.glob("*.toml"))}
BASE_NAMES = sorted(BASES)
VALID_EXPR, ANY_EXPR = expression_strategies()

# the keys the README documents as required, per fault kind
FAULT_REQUIRED = {"expression": ["expression"], "bias": ["value"], "incipient": ["value", "ramp"],
                  "intermittent": ["value", "period", "duty"], "oscillatory": ["amplitude", "frequency"],
                  "loss_of_effectiveness": ["k"], "stuck": [], "free_swinging": [], "saturation": ["limit"]}


def folder(factory) -> Path:
    return Path(tempfile.mkdtemp(dir=factory.getbasetemp()))


def write(path: Path, raw: dict) -> Path:
    path.write_text(toml_text(raw), encoding="utf-8")
    return path


def category(v) -> str:
    if isinstance(v, RawToml):
        return "raw"
    if isinstance(v, bool):
        return "bool"
    if isinstance(v, (int, float)):
        return "number"
    return {str: "string", list: "array", dict: "table"}.get(type(v), type(v).__name__)


def nodes(node, prefix=""):
    """(path, container, key) of every value below ``node``, in the schema's path notation."""
    items = node.items() if isinstance(node, dict) else enumerate(node)
    for k, v in items:
        if isinstance(node, dict):
            path = f"{prefix}.{k}" if prefix else k
        else:
            path = f"{prefix}[{k}]"
        yield path, node, k
        if isinstance(v, (dict, list)):
            yield from nodes(v, path)


def required(raw: dict, path: str, container, key) -> bool:
    """Whether deleting ``container[key]`` (at ``path``) leaves a scenario the README calls invalid."""
    if path in ("name", "robot", "trajectory", "robot.model", "robot.urdf", "robot.modules"):
        return True
    if isinstance(container, list):
        if re.fullmatch(r"trajectory\[\d+\]", path):
            return True                                  # one [[trajectory]] per joint
        if re.fullmatch(r"robot\.joints\[\d+\]", path) and len(container) > 1:
            return True                                  # one [[robot.joints]] per joint, or none
        return all(category(x) == "number" for x in container)   # every number list has a fixed length
    if path.startswith("faults[") and path.count(".") == 1:
        kind = container.get("kind", "expression")
        return key in ("joint", "onset") or key in FAULT_REQUIRED.get(kind, [])
    if path.startswith("robot.modules[") and path.count(".") == 2:
        return key == "kind" or (container.get("kind") == "link" and key in ("offset", "mass"))
    return False


HOSTILE = st.one_of(
    st.sampled_from([["bias"], [], [[]], [[1, 2]], {}, {"a": 1}, {"kind": "bias"}, "", " ", "x", "é", "\x00",
                     "\u202e", "1e3", True, False, 0, -1, -0.0, 1e308, -1e308, 5e-324, math.inf, -math.inf,
                     math.nan, 2**63, -2**63 - 1, 10**400, "a" * 300, "a" * 20_000]),
    st.integers(), st.floats(), st.text(max_size=20), st.booleans(),
    st.lists(st.one_of(st.integers(), st.floats(), st.text(max_size=4)), max_size=4),
    st.dictionaries(st.text(max_size=6), st.one_of(st.integers(), st.text(max_size=4)), max_size=3),
    st.sampled_from([400, 4301, 5000]).map(lambda n: RawToml("9" * n)),
    st.sampled_from([9, 50, 1000, 10_000]).map(lambda d: RawToml("[" * d + "]" * d)),
    st.sampled_from(["1979-05-27T07:32:00Z", "07:32:00", "1979-05-27"]).map(RawToml),
).map(copy.deepcopy)     # sampled lists and tables are shared objects: later mutations must not reach them


def known_bad_value(value, original) -> bool:
    """A value that no field accepts in place of ``original``."""
    if isinstance(value, float) and math.isnan(value):
        return True
    if isinstance(value, int) and not isinstance(value, bool) and not -2**63 <= value < 2**63:
        return True
    if isinstance(value, RawToml):
        return True                      # huge integers, 9+ nested arrays, dates and times
    return category(value) != category(original)


@st.composite
def mutated_scenario(draw):
    """(raw table, known to be invalid, the field where it is). Only a single mutation is judged:
    a second one could undo the first (a deleted trajectory entry, then a deleted joint module)."""
    raw = copy.deepcopy(BASES[draw(st.sampled_from(BASE_NAMES))])
    bad_fields = []
    count = draw(st.sampled_from([1, 1, 1, 2, 3]))
    for _ in range(count):
        places = list(nodes(raw))
        if not places:
            break
        path, container, key = draw(st.sampled_from(places))
        op = draw(st.sampled_from(["replace", "replace", "replace", "delete", "unknown", "duplicate"]))
        if op == "replace":
            value = draw(HOSTILE)
            if known_bad_value(value, container[key]):
                bad_fields.append(path)
            container[key] = value
        elif op == "delete":
            if required(raw, path, container, key):
                bad_fields.append(path)
            del container[key]
        elif op == "unknown":
            tables = [(p, c[k]) for p, c, k in places if isinstance(c[k], dict)] + [("", raw)]
            where, table = draw(st.sampled_from(tables))
            name = draw(st.from_regex(r"unknown_[A-Za-z0-9_-]{0,10}", fullmatch=True))
            table[name] = draw(HOSTILE)
            bad_fields.append(f"{where}.{name}" if where else name)
        elif isinstance(container[key], list) and container[key]:
            entries = container[key]
            entries.append(copy.deepcopy(entries[draw(st.integers(0, len(entries) - 1))]))
            if path in ("trajectory", "robot.joints") or all(category(x) == "number" for x in entries):
                bad_fields.append(path)
    if count > 1:
        return raw, False, None
    return raw, bool(bad_fields), bad_fields[0] if bad_fields else None


@settings(max_examples=budget(4))
@given(case=mutated_scenario())
def test_mutated_scenario_validates_or_refuses_naming_the_field(case, tmp_path_factory):
    raw, bad, field = case
    path = write(folder(tmp_path_factory) / "s.toml", raw)
    res = run_cli(["validate", path])
    check_outcome(res, command="validate", must_refuse=bad, field=field, files=[path])


TOML_VALUES = st.recursive(
    st.one_of(st.integers(), st.floats(), st.text(max_size=10), st.booleans()),
    lambda children: st.one_of(st.lists(children, max_size=4),
                               st.dictionaries(st.text(max_size=8), children, max_size=4)),
    max_leaves=20)
TOP_KEYS = st.one_of(st.sampled_from(["name", "description", "robot", "trajectory", "faults", "simulation",
                                      "observer", "controller", "networks", "baselines", "fdi"]), st.text(max_size=8))


@settings(max_examples=budget(2))
@given(raw=st.dictionaries(TOP_KEYS, TOML_VALUES, max_size=6))
def test_random_document_is_refused(raw, tmp_path_factory):
    path = write(folder(tmp_path_factory) / "s.toml", raw)
    res = run_cli(["validate", path])
    must = not {"name", "robot", "trajectory"} <= set(raw)
    check_outcome(res, command="validate", must_refuse=must, files=[path])


DAMAGE = st.one_of(
    st.tuples(st.just("truncate"), st.floats(0.0, 1.0), st.just(b"")),
    st.tuples(st.just("insert"), st.floats(0.0, 1.0), st.binary(min_size=1, max_size=12)),
    st.tuples(st.just("invalid"), st.floats(0.0, 1.0), st.sampled_from([b"\xff", b"\x00", b"\xc3", b"\x80\x80"])),
    st.tuples(st.sampled_from(["utf-16", "utf-32", "latin-1"]), st.just(0.0), st.just(b"")),
    st.tuples(st.just("binary"), st.just(0.0), st.binary(max_size=3000)),
)


@settings(max_examples=budget(2))
@given(name=st.sampled_from(BASE_NAMES), damage=DAMAGE)
def test_damaged_bytes_validate_or_refuse_naming_the_file(name, damage, tmp_path_factory):
    op, where, piece = damage
    text = (SCENARIO_DIR / f"{name}.toml").read_text(encoding="utf-8")
    data = text.encode("utf-8")
    at = round(where * len(data))
    bad = True
    if op == "truncate":
        data, bad = data[:at], False
    elif op == "insert":
        data, bad = data[:at] + piece + data[at:], False
    elif op == "invalid":
        data = data[:at] + piece + data[at:]
    elif op == "binary":
        data = piece
    else:
        data = (text + "\n# \u00e9t\u00e9\n").encode(op)   # latin-1: the accents are not UTF-8
    path = folder(tmp_path_factory) / "s.toml"
    path.write_bytes(data)
    res = run_cli(["validate", path])
    check_outcome(res, command="validate", must_refuse=bad, files=[path])


# ----------------------------------------------------------------------------- the documented limits

def _set_sim(raw, **kw):
    raw.setdefault("simulation", {}).update(kw)


def _duration_below_one_step(raw, draw):
    dt = raw.get("simulation", {}).get("dt", 1e-4)
    _set_sim(raw, duration=dt * draw(st.sampled_from([0.5, 0.99, 1e-3])))
    raw["faults"] = []
    return "simulation.duration"


def _onset_at_or_after_the_end(raw, draw):
    duration = raw.get("simulation", {}).get("duration", 20.0)
    raw["faults"][0]["onset"] = draw(st.sampled_from([duration, duration * 1.5, 1e15, 1e300, 3600.0 + 1]))
    return "faults[0].onset"


def _gear_ratio_1e200(raw, draw):
    value = draw(st.sampled_from([1e200, 1e308, 1e30]))
    if "modules" in raw["robot"]:
        k = next(i for i, m in enumerate(raw["robot"]["modules"]) if m["kind"] == "joint")
        raw["robot"]["modules"][k]["gear_ratio"] = value
        return f"robot.modules[{k}].gear_ratio"
    raw["robot"].setdefault("joints", [{} for _ in raw["trajectory"]])[0]["gear_ratio"] = value
    return "robot.joints[0].gear_ratio"


def _long_name(raw, draw):
    raw["name"] = "a" * draw(st.sampled_from([300, 1000, 5000]))
    return "name"


def _many_terms(raw, draw):
    n = draw(st.sampled_from([1000, 100_000]))
    raw["trajectory"][0]["cos"] = [[1e-4, 1.0]] * n
    return "trajectory[0].cos"


def _many_faults(raw, draw):
    n = draw(st.sampled_from([65, 1000, 10_000]))
    raw["faults"] = [copy.deepcopy(raw["faults"][0]) for _ in range(n)]
    return "faults"


def _many_joints(raw, draw):
    n = draw(st.sampled_from([65, 100, 2000]))
    joint = {"kind": "joint", "axis": [0.0, 0.0, 1.0]}
    link = {"kind": "link", "offset": [0.1, 0.0, 0.0], "mass": 1.0, "inertia": [0.01, 0.01, 0.01]}
    raw["robot"] = {"modules": [m for _ in range(n) for m in (joint, link)]}
    raw["trajectory"] = [{"offset": 0.0}] * n
    raw["faults"] = []
    return None          # the joints or the trajectory tables: both exceed the limit


def _huge_record_buffer(raw, draw):
    _set_sim(raw, dt=1e-5, control_period=1e-5, duration=2000.0, max_samples=100_000_000)
    raw["simulation"].pop("record_every", None)
    return "simulation"


def _too_many_steps(raw, draw):
    _set_sim(raw, dt=1e-6, control_period=1e-6, duration=draw(st.sampled_from([201.0, 3600.0])))
    return "simulation"


def _kind_is_a_list(raw, draw):
    raw["faults"][0]["kind"] = draw(st.sampled_from([["bias"], [], {"bias": 1}, 1]))
    return "faults[0].kind"


def _table_for_a_number(raw, draw):
    table = draw(st.sampled_from(["controller", "observer", "simulation"]))
    key = {"controller": "k2", "observer": "kappa1", "simulation": "dt"}[table]
    raw.setdefault(table, {})[key] = draw(st.sampled_from([{"a": 1}, [1.0], "1.0", True]))
    return f"{table}.{key}"


LIMITS = [_kind_is_a_list, _table_for_a_number, _duration_below_one_step, _onset_at_or_after_the_end,
          _gear_ratio_1e200, _long_name, _many_terms, _many_faults, _many_joints, _huge_record_buffer, _too_many_steps]


@settings(max_examples=budget(1))
@given(name=st.sampled_from([n for n in BASE_NAMES if BASES[n].get("faults")]),
       limit=st.sampled_from(LIMITS), data=st.data())
def test_documented_limits_are_refused_naming_the_field(name, limit, data, tmp_path_factory):
    raw = copy.deepcopy(BASES[name])
    field = limit(raw, data.draw)
    path = write(folder(tmp_path_factory) / "s.toml", raw)
    res = run_cli(["validate", path])
    check_outcome(res, command="validate", must_refuse=True, field=field, files=[path])


# ----------------------------------------------------------------------------- short runs

EXTREME = st.sampled_from([0.0, -0.0, 1.0, -1.0, 1e-300, 5e-324, 1e6, -1e6, 1e12, -1e12, 1e13, 1e308, -1e308])
RUN_FIELDS = ("controller.", "observer.", "simulation.q0", "simulation.dq0", "simulation.divergence_limit",
              "robot.gravity", "robot.joints", "robot.modules", "faults", "trajectory", "fdi.", "baselines.")


def _nonfinite_constant(text: str) -> bool:
    """A constant expression whose value is inf or nan (so the faulted run must not complete)."""
    try:
        p = parse(text)
    except ExpressionError:
        return False
    if any(op in (OP_Q, OP_DQ, OP_T, OP_TAU) for op in p.code[::2]):
        return False
    return not math.isfinite(p.evaluate(0.0, 0.0, 0.0, 0.0))


@st.composite
def short_run(draw, name=None):
    """(raw, must not complete): a shipped scenario cut to <= 0.02 s with extreme values and expressions."""
    name = name or draw(st.sampled_from(BASE_NAMES))
    raw = copy.deepcopy(BASES[name])
    dt = raw.get("simulation", {}).get("dt", 1e-4)
    duration = dt * draw(st.integers(2, 200))
    _set_sim(raw, duration=duration)
    for f in raw.get("faults", []):
        f["onset"] = duration * draw(st.floats(0.0, 0.5))
    for _ in range(draw(st.integers(0, 3))):
        places = [(p, c, k) for p, c, k in nodes(raw)
                  if category(c[k]) == "number" and p.startswith(RUN_FIELDS) and not p.endswith((".joint", ".onset"))]
        if draw(st.booleans()) and raw.get("faults"):
            k = draw(st.integers(0, len(raw["faults"]) - 1))
            text = draw(st.one_of(VALID_EXPR, ANY_EXPR).map(lambda e: e.text) | st.sampled_from(
                ["1/0", "-1/0", "0/0", "exp(1000)", "log(-1)", "sqrt(-1)", "10**10**10", "1e308*10", "1e308",
                 "exp(q*1000)", "1/(t-t)", "1/sin(0)", "tan(pi/2)", "q/0"]))
            raw["faults"][k] = {"joint": raw["faults"][k]["joint"], "onset": raw["faults"][k]["onset"],
                                "expression": text}
        elif places:
            path, container, key = draw(st.sampled_from(places))
            container[key] = draw(EXTREME)
    period = max(dt, raw["simulation"].get("control_period", dt))
    doomed = any(isinstance(f.get("expression"), str) and _nonfinite_constant(f["expression"])
                 and isinstance(f.get("onset"), float) and f["onset"] <= duration - 2 * period
                 for f in raw.get("faults", []))
    raw["name"] = f"{raw['name']}_{draw(st.integers(0, 999))}"
    return raw, doomed


def _run(raws, tmp_path_factory, data, doomed=()):
    base = folder(tmp_path_factory)
    paths = [write(base / f"s{k}.toml", raw) for k, raw in enumerate(raws)]
    out = base / "out"
    argv = ["run", *paths, "--out", out]
    if not (FUZZ and data.draw(st.integers(0, 49), label="figures if 0") == 0):   # seconds a run
        argv.append("--no-figures")
    if data.draw(st.integers(0, 3), label="detection unless 0"):
        argv.append("--no-detection")
    res = run_cli(argv)
    code = check_outcome(res, command="run", files=paths, out_dir=out, names=[r["name"] for r in raws])
    if any(doomed):
        assert code != 0, f"a non-finite fault ran to completion:\n{res.out}{res.err}"
    return res


@settings(max_examples=budget(1))
@given(case=short_run(), data=st.data())
def test_short_run_completes_diverges_cleanly_or_refuses(case, data, tmp_path_factory):
    raw, doomed = case
    _run([raw], tmp_path_factory, data, [doomed])


@settings(max_examples=budget(0.5))
@given(name=st.sampled_from(BASE_NAMES), data=st.data())
def test_short_batch_keeps_every_run(name, data, tmp_path_factory):
    a, doomed_a = data.draw(short_run(name))
    b = copy.deepcopy(a)
    b["name"] = a["name"] + "_b"
    duration, dt = b["simulation"]["duration"], b["simulation"].get("dt", 1e-4)
    text = data.draw(st.sampled_from(["1/0", "log(-1)", "exp(1000)", "8"]))
    onset = duration * data.draw(st.floats(0.0, 0.5))
    b["faults"] = [{"joint": 1, "onset": onset, "expression": text}]
    doomed_b = text != "8" and onset <= duration - 2 * dt
    _run([a, b], tmp_path_factory, data, [doomed_a, doomed_b])


def test_duplicate_names_in_a_batch_are_refused(tmp_path_factory):
    raw = copy.deepcopy(BASES["paper_config_a"])
    _set_sim(raw, duration=0.01)
    raw["faults"][0]["onset"] = 0.001
    base = folder(tmp_path_factory)
    paths = [write(base / f"s{k}.toml", raw) for k in range(2)]
    res = run_cli(["run", *paths, "--out", base / "out", "--no-figures"])
    check_outcome(res, command="run", must_refuse=True, field="scenario[1].name", files=paths)
    assert not (base / "out" / raw["name"]).exists()


def test_figures_after_a_divergence_with_huge_values(tmp_path_factory):
    """The run stops on a non-finite state; its figures are drawn from the partial trace."""
    raw = copy.deepcopy(BASES["paper_config_b"])
    _set_sim(raw, duration=0.02)
    raw["faults"] = [{"joint": 2, "onset": 0.005, "expression": "1e308*(1+t)"}]
    res = _run_once(raw, tmp_path_factory, ["--no-detection"])
    assert res.code == 1, res.err


def _run_once(raw, tmp_path_factory, extra):
    base = folder(tmp_path_factory)
    path = write(base / "s.toml", raw)
    res = run_cli(["run", path, "--out", base / "out", *extra])
    check_outcome(res, command="run", files=[path], out_dir=base / "out", names=[raw["name"]])
    if res.code != 2:
        assert (base / "out" / raw["name"] / "tracking.png").is_file()
    return res
