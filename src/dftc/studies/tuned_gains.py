"""The shipped tuned gains: ``make tuning`` writes the best trial of every (arm, controller, observer)
tune as src/dftc/tuned/<arm>__<controller>__<observer>.toml (docs/TUNING.md says how each was found).

``tuned_changes`` turns one of them into changes of a run of the same arm, controller and observer
level: the file's [controller], [observer] and [baselines] tables and its fdi margin and filter (the
fields a tune varies) replace the run's, except the fields that say which variant it is (the
controller's kind, compensate and regime, the observer's level), which the run keeps. The robustness
study and campaigns (axis ``gains = ["file", "tuned"]``) use them.
"""
from __future__ import annotations

from pathlib import Path

from dftc.io.scenario import ScenarioError, load

TUNED_DIR = Path(__file__).resolve().parents[1] / "tuned"
KEEP = {"controller": ("kind", "compensate", "regime"), "observer": ("level",), "baselines": ()}
FDI_FIELDS = ("margin", "filter")


def tuned_path(arm: str, controller: str, observer: str, folder=None) -> Path:
    return Path(folder or TUNED_DIR) / f"{arm}__{controller}__{observer}.toml"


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
    the shipped set); ScenarioError naming the file when there is none."""
    path = tuned_path(arm, controller, observer, folder)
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
