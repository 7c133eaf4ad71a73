"""The Optuna study of a tune, asked and told in fixed generations, rebuilt by replay.

Generation g asks its trials from a sampler seeded by (tune.seed, g) on the trials told before it,
then the trials are evaluated and told in trial order. Trial 0 is the file's own gains (each tuned
field's value in the campaign's first run, where it lies in its range; the sampler draws the
others), so that the sampler knows from the first generation on where the file stands; TPE models
from the second generation on (its startup is one generation). The study lives in memory: on resume it is
rebuilt by replaying every finished generation (same asks, checked against the proposals on disk,
same tells), so the sampler's state, CMA-ES's included, is the one an uninterrupted tune had, and
the same file and seed give the same trials whatever the workers' order or where a tune stopped.
"""
from __future__ import annotations

import hashlib
import logging
import warnings

from dftc.studies.tune.objective import TERMS

VIOLATION = "violation"     # the trial's one constraint: feasible at 0


def _quiet() -> None:
    import optuna
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    logging.getLogger("optuna").setLevel(logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)


def generation_seed(seed: int, g: int) -> int:
    """The seed of generation g's sampler: 32 bits of sha256("seed:g")."""
    return int.from_bytes(hashlib.sha256(f"{seed}:{g}".encode()).digest()[:4], "little")


def sampler(tune, g: int):
    """The sampler of generation g (module docstring)."""
    import optuna
    s = generation_seed(tune.seed, g)
    if tune.sampler == "random":
        return optuna.samplers.RandomSampler(seed=s)
    if tune.sampler == "tpe":
        return optuna.samplers.TPESampler(seed=s, n_startup_trials=tune.generation)
    if tune.sampler == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=s, population_size=tune.generation)
    # CMA-ES starts from the middle of the ranges, in log where a range is drawn in log
    return optuna.samplers.CmaEsSampler(seed=s, popsize=max(tune.generation, 2), warn_independent_sampling=False)


def distributions(tune) -> dict:
    import optuna
    return {p.path: optuna.distributions.FloatDistribution(p.low, p.high, log=p.log) for p in tune.params}


def new_study(tune):
    import optuna
    _quiet()
    directions = ["minimize"] * (len(tune.objectives) if tune.multi else 1)
    return optuna.create_study(study_name=tune.name, directions=directions,
                               sampler=optuna.samplers.RandomSampler(seed=0))


def ask(study, tune, g: int) -> list:
    """The trials of generation g (optuna Trial objects, not yet told)."""
    study.sampler = sampler(tune, g)
    dist = distributions(tune)
    n = min(tune.generation, tune.trials - g * tune.generation)
    start = {p.path: p.start for p in tune.params if p.start is not None}
    if g == 0 and start:
        study.enqueue_trial(start)
    return [study.ask(fixed_distributions=dist) for _ in range(n)]


def tell(study, tune, trial, result: dict) -> None:
    if tune.sampler != "cmaes":      # CMA-ES takes no constraint: it is told the penalised value alone
        trial.set_constraint(VIOLATION, float(result["violation"]))      # > 0: infeasible
    trial.set_user_attr("objective", result["objective"])
    for k in TERMS:
        trial.set_user_attr(k, result["terms"][k])
    study.tell(trial, result["values"] if len(result["values"]) > 1 else result["values"][0])


def importances(study, tune, results: list[dict]) -> dict:
    """Optuna's parameter importances (PED-ANOVA: how much each parameter's distribution differs
    between the best trials and all of them) for the objective over the feasible trials; {} with
    fewer than 4 of them or one parameter."""
    import optuna
    ok = {r["number"] for r in results if r["feasible"]}
    if len(ok) < 4 or len(tune.params) < 2:
        return {}
    trials = [t for t in study.get_trials(deepcopy=False) if t.number in ok]
    sub = optuna.create_study(directions=["minimize"])
    for t in trials:
        sub.add_trial(optuna.trial.create_trial(params=t.params, distributions=t.distributions,
                                                value=float(t.user_attrs["objective"])))
    evaluator = optuna.importance.PedAnovaImportanceEvaluator()
    return {k: float(v) for k, v in optuna.importance.get_param_importances(sub, evaluator=evaluator).items()}


def export_journal(study, path) -> None:
    """The study as an Optuna journal file (optuna.load_study(storage=JournalStorage(...)) reads it),
    written beside ``path`` and renamed into place."""
    import optuna
    from optuna.storages.journal import JournalFileBackend
    from dftc.io.atomic import replacing
    with replacing(path) as tmp:
        tmp.unlink()
        storage = optuna.storages.JournalStorage(JournalFileBackend(str(tmp)))
        optuna.copy_study(from_study_name=study.study_name, from_storage=study._storage, to_storage=storage)
        del storage
