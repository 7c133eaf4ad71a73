"""The common path in a few calls: load a scenario, change it, simulate, measure, plot, compare.

>>> import dftc
>>> sc = dftc.load("paper_config_a").replace("simulation.duration", 8.0)   # doctest: +SKIP
>>> trace = dftc.simulate(sc)                                              # doctest: +SKIP
>>> dftc.metrics(trace)["joints"][0]["tracking_rmse_post"]                 # doctest: +SKIP
>>> dftc.plot(trace, "out/figures")                                        # doctest: +SKIP
"""
from __future__ import annotations

from pathlib import Path

from dftc.io.scenario import Scenario


def load(source: str | Path | dict) -> Scenario:
    """A validated scenario from a shipped name, a TOML file or a dict.

    Parameters
    ----------
    source : str, Path or dict
        The name of a shipped scenario (``"paper_config_a"``), the path of a ``.toml`` file, or a
        dict with the file's tables.

    Returns
    -------
    Scenario
        Read-only; derive variants with ``Scenario.replace("controller.rho2", 150.0)``.

    Raises
    ------
    ScenarioError
        On the first field that is missing, unknown or out of range, in one line naming it.
    """
    from dftc.io import scenario
    if isinstance(source, dict):
        return scenario.from_dict(source)
    return scenario.resolve(str(source))


def simulate(scenario: Scenario | str | Path | dict):
    """Run one scenario to its end, or to divergence; returns its Trace.

    Parameters
    ----------
    scenario : Scenario, or anything ``load`` takes

    Returns
    -------
    Trace
        The recorded signals (``trace.signals``, ``trace.t``), ``trace.completed`` and, for a
        run that stopped early, ``trace.message`` (when, on which joint, in what state).
    """
    from dftc.engine.sim import simulate as run
    return run(scenario if isinstance(scenario, Scenario) else load(scenario))


def simulate_many(scenarios, threads: int | None = None) -> list:
    """Run scenarios of one arm side by side on ``threads`` threads (one compiled loop per run).

    Parameters
    ----------
    scenarios : list of Scenario
        One arm and one time grid (a batch refuses others, naming the field).
    threads : int, optional
        Cores to use (default: all).

    Returns
    -------
    list of Trace
        Each bit-identical to ``simulate`` of its scenario.
    """
    from dftc.engine.batch import simulate_many as run
    return run(list(scenarios), threads)


def metrics(trace) -> dict:
    """The per-run and per-joint metrics of a Trace (what ``metrics.json`` holds, without detection).

    Parameters
    ----------
    trace : Trace

    Returns
    -------
    dict
        ``completed``, ``joints`` (one dict per joint: tracking errors before and after the
        fault, fault-estimate RMSE and NRMSE, torque, settling time, ...) and the run's totals.
    """
    from dftc.analysis.metrics import run_metrics
    return run_metrics(trace)


def plot(trace, out_dir: str | Path) -> list[Path]:
    """Draw a Trace's figures (fault estimates, tracking, errors and torques) into ``out_dir``.

    Returns
    -------
    list of Path
        The PNG files written.
    """
    from dftc.figures.plots import plot_run
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    return plot_run(trace, out_dir)


def compare(scenario: Scenario | str | Path | dict, out_dir: str | Path, threads: int | None = None) -> list[dict]:
    """Every controller, gain regime and observer level (the registered ones included) on one
    scenario's faults; writes ``comparison.csv`` and ``comparison.png`` into ``out_dir``.

    Returns
    -------
    list of dict
        One row per variant and joint, as in ``comparison.csv``.
    """
    from dftc.studies.outputs import prepare_output
    from dftc.studies.compare import check, compare as run
    sc = scenario if isinstance(scenario, Scenario) else load(scenario)
    check(sc, threads)
    prepare_output(out_dir)
    return run(sc, out_dir, threads)
