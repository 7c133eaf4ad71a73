"""The shipped tuned gains: ``make tuning`` writes the best trial of every (arm, controller, observer)
tune as src/dftc/tuned/<arm>__<controller>__<observer>.toml (docs/TUNING.md says how each was found).

``tuned_changes`` turns one of them into changes of a run of the same arm, controller and observer
level: the file's [controller], [observer] and [baselines] tables and its fdi margin and filter (the
fields a tune varies) replace the run's, except the fields that say which variant it is (the
controller's kind, compensate and regime, the observer's level), which the run keeps. The robustness
study and campaigns (axis ``gains = ["file", "tuned"]``) use them.

A variant whose tune found no feasible trial has no file; the folder's index (UNTUNED, written by make
tuning) lists it, and ``tuned_changes`` then changes nothing: the run keeps its own gains.
"""
from __future__ import annotations

import json
from pathlib import Path

from dftc.io.scenario import ScenarioError, load

TUNED_DIR = Path(__file__).resolve().parents[1] / "tuned"
KEEP = {"controller": ("kind", "compensate", "regime"), "observer": ("level",), "baselines": ()}
FDI_FIELDS = ("margin", "filter")
UNTUNED = "untuned.json"      # {"variants": [<arm>__<controller>__<observer>, ...]}: no feasible trial


def variant_name(arm: str, controller: str, observer: str) -> str:
    """A tuned variant's name: its tune's, its file's stem and its entry in the index."""
    return f"{arm}__{controller}__{observer}"


def tuned_path(arm: str, controller: str, observer: str, folder=None) -> Path:
    return Path(folder or TUNED_DIR) / f"{variant_name(arm, controller, observer)}.toml"


def untuned(folder=None) -> tuple[str, ...]:
    """The variants the folder's index lists as having no feasible trial (none without an index)."""
    path = Path(folder or TUNED_DIR) / UNTUNED
    if not path.is_file():
        return ()
    try:
        names = json.loads(path.read_text())["variants"]
    except (ValueError, KeyError, TypeError) as e:
        raise ScenarioError(f"{path}: not an index of untuned variants ({e})") from None
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise ScenarioError(f"{path}: variants must be a list of names")
    return tuple(names)


def write_untuned(names, considered, folder=None) -> None:
    """The folder's index after tuning the variants ``considered``: those of ``names`` (no feasible
    trial) join it and lose their file (a stale one would be taken), the others leave it."""
    from dftc.io.atomic import write_text
    folder = Path(folder or TUNED_DIR)
    for n in names:
        (folder / f"{n}.toml").unlink(missing_ok=True)
    keep = set(untuned(folder)) - set(considered) | set(names)
    write_text(folder / UNTUNED, json.dumps({"variants": sorted(keep)}, indent=1) + "\n")


def _leaves(prefix: str, table: dict, keep: tuple) -> dict:
    out = {}
    for k, v in table.items():
        if k in keep:
            continue
        if isinstance(v, dict):
            out.update(_leaves(f"{prefix}.{k}", v, ()))
        else:
            out[f"{prefix}.{k}"] = v
    return out


def tuned_changes(arm: str, controller: str, observer: str, folder=None) -> dict:
    """The dotted-path changes of the tuned file of (arm, controller, observer) in ``folder`` (default:
    the shipped set); none where the index lists it as untuned; ScenarioError naming the file when the
    folder has neither."""
    path = tuned_path(arm, controller, observer, folder)
    if not path.is_file() and path.stem in untuned(folder):
        return {}
    if not path.is_file():
        where = "the shipped tuned gains" if folder is None else str(folder)
        raise ScenarioError(f"gains = \"tuned\": no tuned gains for arm {arm}, controller {controller}, observer "
                            f"{observer} in {where} (expected {path.name}; make tuning writes them)")
    given = load(path).given
    out = {}
    for table, keep in KEEP.items():
        out.update(_leaves(table, given.get(table, {}), keep))
    fdi = given.get("fdi", {})
    out.update({f"fdi.{k}": fdi[k] for k in FDI_FIELDS if k in fdi})
    return out


def tuned_arms(folder=None) -> tuple[str, ...]:
    """The arms the folder holds tuned gains for."""
    return tuple(sorted({p.name.split("__")[0] for p in Path(folder or TUNED_DIR).glob("*__*__*.toml")}))
