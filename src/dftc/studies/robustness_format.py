"""What the sections of ROBUSTNESS.md share: the number formats, the comparisons' wording and the
lookups into robustness.json (``_Study``)."""
from __future__ import annotations

PASS_SHARE = 0.9       # a per-run criterion holds for a variant when at least this share of its runs meet it
SAME_WITHIN = 0.02     # two medians within 2 % of each other count as equal


# ----------------------------------------------------------------------------- formatting

def _g(x, spec=".3g") -> str:
    return "—" if x is None else format(x, spec)


def _pct(x) -> str:
    return "—" if x is None else f"{100.0 * x:.0f} %"


def _q(stat: dict) -> str:
    """median (p90) of a robustness.quantiles dict."""
    if not stat or stat["median"] is None:
        return "—"
    return f"{_g(stat['median'])} ({_g(stat['p90'])})"


def _table(head, body) -> list[str]:
    return ["| " + " | ".join(head) + " |", "|" + "---|" * len(head), *("| " + " | ".join(r) + " |" for r in body)]


def _verdict(k: int, n: int) -> str:
    if n == 0:
        return "not measured"
    return "survives" if k == n else ("does not survive" if k == 0 else f"partly ({k} of {n})")


def _compare(a, b) -> str:
    """'lower', 'higher' or 'the same' for a against b (medians), SAME_WITHIN apart at least."""
    if a is None or b is None:
        return "not comparable"
    if abs(a - b) <= SAME_WITHIN * max(abs(a), abs(b)):
        return "the same"
    return "lower" if a < b else "higher"


def _change(a, b) -> str:
    """a relative to b as a signed percentage."""
    if a is None or b is None or b == 0:
        return "—"
    return f"{100.0 * (a - b) / b:+.0f} %"


# ----------------------------------------------------------------------------- lookups

class _Study:
    def __init__(self, doc: dict):
        self.meta, self.s, self.rows = doc["meta"], doc["summary"], doc["rows"]
        self.main = {(r["scenario"], r["controller"], r["observer"]): r for r in self.s["main"]}
        self.scenarios = list(dict.fromkeys(r["scenario"] for r in self.s["main"]))

    def m(self, scenario, controller, observer, key, stat="median"):
        r = self.main.get((scenario, controller, observer))
        if r is None:
            return None
        v = r[key]
        return v[stat] if isinstance(v, dict) else v

    def runs(self, study, **labels) -> list[dict]:
        return [r for r in self.rows if r["study"] == study and all(r[k] == v for k, v in labels.items())]

