"""The common path in a few calls: load a scenario, change it, simulate, measure, detect, plot, compare.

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


def loads(text: str) -> Scenario:
    """A validated scenario from TOML text, such as ``Scenario.to_toml()`` writes: ``loads(sc.to_toml()) == sc``.

    Raises
    ------
    ScenarioError
        On text that is not TOML or on the first field that is not valid, in one line naming it.
    """
    from dftc.io.scenario import loads as read
    return read(text)


def simulate(scenario: Scenario | str | Path | dict):
    """Run one scenario to its end, or to divergence; returns its Trace.

    Parameters
    ----------
    scenario : Scenario, or anything ``load`` takes

    Returns
    -------
    Trace
        The recorded signals (``trace.signals``, ``trace.t``), ``trace.completed`` and, for a
        run that stopped early, ``trace.message`` (when, on which joint, in what state); it
        carries its scenario (``trace.ran``, saved in trace.npz) for ``detect``.
    """
    from dftc.engine.sim import simulate as run
    sc = scenario if isinstance(scenario, Scenario) else load(scenario)
    return run(sc)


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
    scenarios = list(scenarios)
    return run(scenarios, threads)


def detect(trace, scenario: Scenario | None = None) -> dict:
    """The fault detection of a run, exactly as ``dftc run`` writes it into metrics.json (``detection``).

    It simulates the scenario's ``fdi.calibration_runs`` fault-free runs (each with its own noise),
    sets each joint's threshold from them and judges the run's residuals against them
    (analysis/fdi.py). A run that skipped samples (``simulation.record_every`` > 1) is simulated
    again, handed the thresholds, so that its alarms are those of every control sample.

    Parameters
    ----------
    trace : Trace
        From ``simulate`` (it carries its scenario) or ``Trace.load`` of a trace.npz that ``dftc run``
        wrote.
    scenario : Scenario, optional
        The scenario the trace ran, for a trace that does not carry it.

    Returns
    -------
    dict
        ``joints`` (per joint: ``threshold``, ``first_alarm``, ``detection_delay``), ``isolated_joint``,
        ``false_alarms``, ``thresholds``, ``calibration_runs``, ``settings``; or ``skipped`` (why there
        is none: no fault, a calibration run that diverged or is too short) with ``settings``.
    """
    from dftc.studies.results import detect as run, scenario_of
    return run(trace, scenario_of(trace, scenario))


def metrics(trace, detection: bool = False, scenario: Scenario | None = None) -> dict:
    """The per-run and per-joint metrics of a Trace (what ``metrics.json`` holds).

    Parameters
    ----------
    trace : Trace
    detection : bool, optional
        Also ``detection``, as ``detect(trace)`` (it runs the calibration runs); ``dftc run`` writes
        it for a scenario with faults.
    scenario : Scenario, optional
        With ``detection``: the scenario the trace ran, for a trace that does not carry it.

    Returns
    -------
    dict
        ``completed``, ``joints`` (one dict per joint: tracking errors before and after the
        fault, fault-estimate RMSE and NRMSE, torque, settling time, ...) and the run's totals.
    """
    from dftc.analysis.metrics import run_metrics
    m = run_metrics(trace)
    if detection:
        m["detection"] = detect(trace, scenario)
    return m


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
