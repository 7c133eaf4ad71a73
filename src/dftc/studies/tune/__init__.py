"""Tuning: gains found by an optimizer over a campaign's evaluation set, checked on a held-out set
(docs/TUNING_FILES.md).

``load(path)`` / ``resolve(name or path)`` read a tuning file; ``run_tune(tune, out)`` runs what is
missing and writes the outputs; ``replay(out, trial)`` re-runs one trial and checks its rows.
"""
from __future__ import annotations

from dftc.studies.tune.spec import SHIPPED_TUNINGS, Tune, from_dict, load, resolve

__all__ = ["SHIPPED_TUNINGS", "Tune", "from_dict", "load", "resolve", "run_tune", "replay"]


def run_tune(*args, **kwargs):
    """execute.run_tune (imports Optuna and Dask only when called)."""
    from dftc.studies.tune.execute import run_tune as run
    return run(*args, **kwargs)


def replay(*args, **kwargs):
    """trial_replay.replay: one trial again, its rows checked bit for bit."""
    from dftc.studies.tune.trial_replay import replay as again
    return again(*args, **kwargs)
