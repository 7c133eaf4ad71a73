"""Property-based tests of campaign files: mutations of the shipped campaigns (a value of another
type or out of range anywhere, unknown and missing keys, samplers where lists belong) are either
a valid campaign or refused with one ScenarioError line naming a field; never another exception."""
from __future__ import annotations

import copy
import tomllib
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

import dftc
from dftc.studies.campaign import expand, spec
from dftc.io.schema import ScenarioError

from conftest import budget

FILES = {p.stem: tomllib.loads(p.read_text(encoding="utf-8"))
         for p in sorted((Path(dftc.__file__).parent / "campaigns").glob("*.toml"))}
VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(-10, 10), st.integers(-2 ** 63, 2 ** 63 - 1),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
    st.lists(st.one_of(st.integers(-5, 300), st.floats(-1e3, 1e3), st.text(max_size=5)), max_size=4),
    st.fixed_dictionaries({"from": st.integers(-3, 5), "to": st.integers(-3, 5)}),
    st.fixed_dictionaries({"uniform": st.lists(st.floats(-10, 10), max_size=3)}),
    st.dictionaries(st.text(max_size=8), st.integers(0, 3), max_size=2),
)
KEYS = st.sampled_from(["name", "description", "bases", "mode", "samples", "sampler_seed", "chunk_size", "set",
                        "axes", "recovery", "fault_parameters", "axes.controller", "axes.observer", "axes.seed",
                        "axes.fault_kind", "axes.fault_joint", "axes.fault_onset", "axes.fault_magnitude",
                        "axes.regime", "axes.preset", "axes.controller.k2", "set.simulation.duration",
                        "recovery.time", "recovery.tolerance", "fault_parameters.incipient", "unknown",
                        "axes.fault_magnitude.bias", "set.faults"])


def _mutate(raw: dict, key: str, value, delete: bool) -> dict:
    raw = copy.deepcopy(raw)
    head, _, rest = key.partition(".")
    if not rest:
        node, leaf = raw, head
    else:
        node = raw.setdefault(head, {})
        if not isinstance(node, dict):
            return raw
        leaf = rest
    if delete:
        node.pop(leaf, None)
    else:
        node[leaf] = value
    return raw


@settings(max_examples=budget(2.0))
@given(name=st.sampled_from(sorted(FILES)), key=KEYS, value=VALUES, delete=st.booleans())
def test_a_mutated_campaign_is_valid_or_refused_in_one_line(name, key, value, delete):
    raw = _mutate(FILES[name], key, value, delete)
    try:
        c = spec.from_dict(raw)
    except ScenarioError as exc:
        text = str(exc)
        assert text and "\n" not in text and ":" in text
        return
    assert 1 <= expand.count(c) <= spec.MAX_RUNS
