"""``dftc tuning``: every controller with every observer level tuned on configurations A and B under the
realistic preset, the same budget for each, then judged on held-out seeds and faults (docs/TUNING.md).

Each variant (arm, controller, observer) is one tune (studies/tune/) of its own tuning file, written
to DIR/<variant>/tune.toml: the evaluation set is two seeds with and without the 1 kg payload,
fault-free runs and bias faults of 8 and 64 N m on every joint (3 s runs, the shipped campaign's
length; 8 N m is configuration A's fault in the robustness study, where a noisy estimate shows); the
held-out set is five other seeds with bias faults of 8, 16 and 64 N m and an incipient fault of
64 N m. A trial is feasible with no divergence and no false alarm in any run (CONSTRAINTS). The
study gains (campaign_paper's [set]: the practical regime with k2 = 20, mu = 20, rho2 = 2,
eta_g = 0) are written into the base scenario, so that they are the tune's own gains ("base") and
every tuned field starts from them; the paper's gains (the shipped file, the printed regime) run on
the held-out set beside them. One LocalCluster serves every tune.
"""
from __future__ import annotations

import json
from pathlib import Path

from dftc.io.atomic import write_text
from dftc.io.scenario import shipped
from dftc.io.toml_out import dumps
from dftc.studies.regimes import CONTROLLERS, observers, variant
from dftc.studies.tuned_gains import variant_name
from dftc.studies.robustness_cases import STUDY_GAINS   # the gains of docs/ROBUSTNESS.md, on the practical regime

ARMS = ("paper_config_a", "paper_config_b")
TRIALS = 24                   # per variant: three generations of eight (make tuning within about an hour)
GENERATION = 8
DFTC = {"controller.k2": {}, "controller.mu": {}, "controller.rho2": {}, "controller.rho1": {},
        "controller.boundary_layer": {"low": 0.005, "high": 0.5}, "controller.eta_f": {}}
PARAMS = {
    "dftc": DFTC, "dftc_nocomp": DFTC,
    "pid": {"baselines.pid.bandwidth": {}},
    "computed_torque": {"baselines.computed_torque.bandwidth": {}},
    "smc": {"baselines.smc.lambda": {}, "baselines.smc.gain": {}, "baselines.smc.boundary_layer": {}},
    "local": {"observer.kappa1": {}, "observer.kappa2": {}, "observer.sigma": {}, "observer.eta_f": {},
              "observer.lambda": {}},
    "torque_sensor": {"observer.bandwidth": {}},
    "model_based": {"observer.bandwidth": {}},
    "momentum": {"observer.bandwidth": {}},
    "truth": {},                  # the true fault: only the detection settings
}
TRAIN_FAULTS = {"bias": [8.0, 64.0]}                            # N m, on every joint
HELD_OUT_FAULTS = {"bias": [8.0, 16.0, 64.0], "incipient": [64.0]}
# no divergence, and no false alarm in any run: a healthy joint of a faulty run that alarms is a
# misisolated fault (the wrong module flagged), not only a nuisance
CONSTRAINTS = {"diverged": 0, "false_alarms": 0, "faulty_false_alarms": 0}
FDI = {"fdi.margin": {"low": 1.2, "high": 5.0}, "fdi.filter": {"low": 0.001, "high": 0.05}}


def variants() -> list[tuple[str, str, str]]:
    return [(a, c, o) for a in ARMS for c in CONTROLLERS for o in observers()]


def write_base(arm: str, folder: Path) -> Path:
    """The shipped arm with the study gains, as a scenario file of its own."""
    # the practical regime as the robustness study and campaigns run it (regimes.variant: the printed
    # file's switching gains, boundary layer and eta_p give way to the regime's), then the study gains
    sc = variant(shipped(arm), "dftc", "practical").replace({"name": arm, **STUDY_GAINS})
    path = folder / f"{arm}_study.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text(path, f"# {arm} with the study gains (docs/ROBUSTNESS.md)\n" + dumps(sc.given))
    return path


def tuning_file(arm: str, controller: str, observer: str, base: str, trials: int) -> dict:
    """The tuning file of one variant (module docstring); ``base`` relative to the file's folder."""
    params = {**PARAMS.get(controller, {}), **PARAMS.get(observer, {}), **FDI}
    return {
        "name": variant_name(arm, controller, observer), "bases": [base], "chunk_size": 64,
        "set": {"simulation.duration": 3.0, "simulation.control_period": 1e-3, "simulation.dt": 2e-4},
        "axes": {"controller": [controller], "regime": ["practical"], "observer": [observer], "preset": ["realistic"],
                 "uncertainty.payload_mass": [0.0, 1.0], "seed": {"from": 1, "to": 2},
                 "fault_kind": ["none", *TRAIN_FAULTS], "fault_magnitude": TRAIN_FAULTS, "fault_joint": "all",
                 "fault_onset": [1.5]},
        "recovery": {"time": 1.0, "tolerance": 0.1},
        "held_out": {"seed": {"from": 21, "to": 25}, "fault_kind": ["none", *HELD_OUT_FAULTS],
                     "fault_magnitude": HELD_OUT_FAULTS},
        "tune": {"sampler": "tpe", "seed": 1, "trials": trials, "generation": GENERATION, "params": params,
                 "constraints": CONSTRAINTS},
    }


def paper_campaign(tune, arm: str):
    """The held-out set on the shipped arm in the printed regime (the paper's gains)."""
    from dftc.studies.campaign.spec import from_dict
    raw = {k: v for k, v in tune.raw.items() if k not in ("tune", "held_out")}
    axes = {**raw["axes"], **tune.raw["held_out"], "regime": ["paper"]}
    return from_dict({**raw, "name": f"{tune.name}_paper"[:100], "bases": [arm], "axes": axes})


def worker_seconds(folder: Path) -> float:
    """Seconds of worker time of every chunk a variant's tune ran (its timing parts), however often it
    was resumed."""
    import pyarrow.parquet as pq
    total = 0.0
    for f in folder.glob("**/timing/part-*.parquet"):
        t = pq.read_table(f, columns=["chunk_wall_s"]).column(0)
        total += float(t[0].as_py()) if len(t) else 0.0
    return total


def within(runs: list[dict], delay: float) -> dict:
    """The share of the judged faulty runs (a fault on a joint, thresholds calibrated) detected on the
    faulty joint, isolated to it, within ``delay`` s of the onset."""
    judged = [r for r in runs if r["fault_kind"] != "none" and r["faulty_joint"] is not None and r["calibrated"]]
    ok = sum(1 for r in judged if r["detected"] and r["isolated_correctly"] and r["detection_delay"] <= delay)
    return {"successes": ok, "n": len(judged)}


def within_by_kind(folder: Path, fault_parameters: dict, delay: float) -> dict:
    """within() of a held-out set's runs per fault kind, with ``reachable``: the share a perfect
    estimate could isolate within ``delay`` against the same thresholds (tune/reach.py; None for a
    kind that is not a function of time alone)."""
    from dftc.studies.campaign.store import Store
    from dftc.studies.tune.reach import reachable
    runs, joints = Store(folder).read("runs").to_pylist(), Store(folder).read("joints").to_pylist()
    out = {}
    for kind in dict.fromkeys(r["fault_kind"] for r in runs if r["fault_kind"] != "none"):
        mine = [r for r in runs if r["fault_kind"] == kind]
        out[kind] = {**within(mine, delay), "reachable": reachable(mine, joints, fault_parameters, delay)}
    return out


def run_study(out, docs=None, trials: int = TRIALS, workers=None, only=None, log=print, tuned=None) -> dict:
    """Every variant's tune in DIR/<variant>/ (resumable), the paper gains' held-out runs, and
    DIR/tuning.json; with ``docs``, docs/TUNING.md and ``tuned``/<variant>.toml (default src/dftc/tuned/)."""
    from dftc.studies.campaign.execute import connect
    from dftc.studies.campaign.summary import rates
    from dftc.studies.tune import from_dict, run_tune
    from dftc.studies.tune.execute import Evaluator
    from dftc.studies.tune.store import trial_label
    from dftc.studies.tune.trials import trial_campaign
    from dftc.studies.tuning_doc import write_doc
    out = Path(out)
    for a in ARMS:
        write_base(a, out / "bases")
    bases = {a: f"../bases/{a}_study.toml" for a in ARMS}
    client, cluster = connect(None, workers)
    rows = []
    try:
        for arm, controller, observer in variants():
            name = variant_name(arm, controller, observer)
            if only and name not in only:
                continue
            raw = tuning_file(arm, controller, observer, bases[arm], trials)
            folder = out / name
            folder.mkdir(parents=True, exist_ok=True)
            write_text(folder / "tune.toml", dumps(raw))
            tune = from_dict(raw, str(folder / "tune.toml"))
            res = run_tune(tune, folder, scheduler=client, progress=False)
            sets = {"study": res["file_gains"]["held_out"]}
            best = res["best"]
            held = {"study": (folder / "held_out" / "base")}
            if best is not None:
                held["tuned"] = folder / "held_out" / trial_label(best["number"])
            if controller.startswith("dftc"):
                paper = folder / "held_out" / "paper"
                Evaluator(client).run([("paper", trial_campaign(paper_campaign(tune, arm), "paper", {}), paper)],
                                      lambda *a: None)
                held["paper"] = paper
            from dftc.studies.campaign.store import Store
            row = {"arm": arm, "controller": controller, "observer": observer, "trials": len(res["trials"]),
                   "feasible": sum(r["feasible"] for r in res["trials"]), "best": best,
                   "objective": {"study": sets["study"]["objective"] if sets["study"] else None,
                                 "tuned": res["held_out"].get(str(best["number"]), {}).get("objective") if best else None},
                   "held_out": {k: rates(Store(p).read("runs").to_pylist()) for k, p in held.items()},
                   "within_50ms": {k: within(Store(p).read("runs").to_pylist(), 0.05) for k, p in held.items()},
                   "within_50ms_by_kind": {k: within_by_kind(p, tune.held_out.fault_parameters, 0.05)
                                           for k, p in held.items()},
                   "wall_s": res["wall_s"], "worker_s": worker_seconds(folder)}
            rows.append(row)
            if log:
                log(f"{name}: {row['feasible']} of {row['trials']} trials feasible, "
                    + (f"best {best['objective']:.3g}" if best else "none feasible") + f" ({res['wall_s']:.0f} s)")
    finally:
        import logging
        logging.getLogger("distributed").setLevel(logging.CRITICAL)    # the workers' last heartbeats
        client.close()
        cluster.close()
    doc = {"trials": trials, "generation": GENERATION, "faults": {"train": TRAIN_FAULTS, "held_out": HELD_OUT_FAULTS},
           "variants": rows}
    write_text(out / "tuning.json", json.dumps(doc, indent=1, default=str) + "\n")
    if docs is not None:
        write_doc(doc, out, Path(docs), tuned)
    return doc
