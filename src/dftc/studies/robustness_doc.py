"""ROBUSTNESS.md, generated from robustness.json alone.

Every number in the text is a value of the rows or computed from them here, and every verdict and
every comparison's wording is decided by those numbers, so the document stays true when they change.

The verdict is in robustness_verdicts.py, the other sections in robustness_sections.py, what they
share in robustness_format.py.
"""
from __future__ import annotations

from dftc.studies.robustness_format import PASS_SHARE, SAME_WITHIN, _Study, _table  # noqa: F401
from dftc.studies.robustness_sections import (_adaptation, _definitions, _diagnosis, _false_alarms, _header,
                                              _practical_as_is, _scenario_tables, _sweeps)
from dftc.studies.robustness_tuned import after_tuning
from dftc.studies.robustness_verdicts import BASELINES, DECENTRALIZED_LEVELS, DFTC, verdicts  # noqa: F401


def document(doc: dict, image_prefix: str = "figures/") -> str:
    """The whole ROBUSTNESS.md."""
    st = _Study(doc)
    v = verdicts(st)
    survive = sum(1 for x in v if x["verdict"] == "survives")
    lines = [*_header(st), "## Verdict", "",
             f"{survive} of {len(v)} claims survive the realistic preset. Each line: where the claim comes from, "
             "what decides it here, what was measured.", "",
             *_table(["source", "claim", "criterion", "measured", "verdict"],
                     [[x["source"], x["claim"], x["criterion"], x["measured"], f"**{x['verdict']}**"] for x in v]),
             "", *_definitions(st), *_practical_as_is(st), *_false_alarms(st), *_adaptation(st),
             *_sweeps(st, image_prefix), *_diagnosis(st), *after_tuning(doc), *_scenario_tables(st)]
    return "\n".join(lines).rstrip() + "\n"


__all__ = ["document", "verdicts"]
