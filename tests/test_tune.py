"""dftc tune: the file's checks, determinism, resume after a kill, the optimum a grid search finds,
held-out seeds, the outputs and the replay."""
import copy
import json
import os
import signal
import subprocess
import sys
import time
import tomllib

import numpy as np
import pytest

from dftc.io.schema import ScenarioError
from dftc.studies.tune import from_dict, run_tune
from dftc.studies.tune.execute import SYNCHRONOUS, Evaluator
from dftc.studies.tune.trials import result_of, trial_campaign
from dftc.studies.tune.trial_replay import replay

# a cheap problem: configuration A, ideal, the torque-sensor level, one bias fault; the tracking term
# alone over controller.mu has an interior minimum (near mu = 80 on [1, 1000])
CHEAP = {"name": "cheap", "bases": ["paper_config_a"], "chunk_size": 16,
         "set": {"simulation.duration": 2.5, "simulation.control_period": 1e-3, "simulation.dt": 5e-4},
         "axes": {"controller": ["dftc"], "regime": ["practical"], "observer": ["torque_sensor"], "preset": ["ideal"],
                  "seed": [1], "fault_kind": ["none", "bias"], "fault_magnitude": {"bias": [16.0]},
                  "fault_joint": [1], "fault_onset": [1.0]},
         "recovery": {"time": 0.5, "tolerance": 0.05}, "held_out": {"seed": [2]},
         "tune": {"sampler": "tpe", "seed": 3, "trials": 24, "generation": 4,
                  "params": {"controller.mu": {"low": 1.0, "high": 1000.0}},
                  "objective": {"weights": {"recovery": 0, "tracking": 1, "worst_joint": 0, "estimate": 0,
                                            "detection": 0, "delay": 0, "chattering": 0}}}}


def cheap(**tune):
    raw = copy.deepcopy(CHEAP)
    raw["tune"].update(tune)
    return raw


def test_a_small_tune_finds_the_optimum_of_a_grid_search(tmp_path):
    t = from_dict(cheap())
    ev, grid = Evaluator(SYNCHRONOUS), {}
    for i, mu in enumerate(np.geomspace(1.0, 1000.0, 16)):
        c = trial_campaign(t.campaign, i, {"controller.mu": float(mu)})
        ev.run([(i, c, tmp_path / "grid" / str(i))],
               lambda k, c, s, mu=mu: grid.__setitem__(float(mu), result_of(t, c, s, k, {})["objective"]))
    mu_grid = min(grid, key=grid.get)
    assert 20.0 < mu_grid < 200.0                   # the minimum is inside the range
    res = run_tune(t, tmp_path / "tune", scheduler=SYNCHRONOUS)
    best = res["best"]
    assert best["objective"] <= 1.15 * grid[mu_grid]
    assert 20.0 < best["params"]["controller.mu"] < 200.0
    assert best["objective"] == min(r["objective"] for r in res["trials"] if r["feasible"])
    # trial 0 is the file's own mu = 100, 1.2 x the grid's least (near mu = 63): the tune finds better
    assert res["trials"][0]["params"] == {"controller.mu": 100.0}
    assert res["trials"][0]["objective"] > 1.15 * grid[mu_grid]


def test_trial_0_is_the_files_own_gains_run_as_the_file_runs_them(tmp_path):
    res = run_tune(from_dict(cheap(trials=4)), tmp_path / "t", scheduler=SYNCHRONOUS)
    first = res["trials"][0]
    assert first["params"] == {"controller.mu": 100.0}
    assert first["objective"] == res["file_gains"]["evaluation"]["objective"]     # the same runs, bit for bit
    assert res["best"]["number"] != "base"       # a tie goes to the trial: best.toml names it


def test_the_same_file_and_seed_give_the_same_trials_and_another_seed_other_ones(tmp_path):
    a = run_tune(from_dict(cheap(trials=8)), tmp_path / "a", scheduler=SYNCHRONOUS)
    b = run_tune(from_dict(cheap(trials=8)), tmp_path / "b", scheduler=SYNCHRONOUS)
    c = run_tune(from_dict(cheap(trials=8, seed=4)), tmp_path / "c", scheduler=SYNCHRONOUS)
    assert a["trials"] == b["trials"] and a["best"] == b["best"]
    assert [r["params"] for r in a["trials"]] != [r["params"] for r in c["trials"]]
    assert (tmp_path / "a" / "results.json").read_bytes() == (tmp_path / "b" / "results.json").read_bytes()


@pytest.mark.parametrize("sampler", ["cmaes", "random", "nsga2"])
def test_every_sampler_replays_its_generations_when_resumed(tmp_path, sampler):
    """A tune stopped after its first generation and resumed proposes what an uninterrupted one does."""
    raw = cheap(sampler=sampler, trials=8, generation=4)
    if sampler == "nsga2":
        raw["tune"]["objective"] = {"objectives": ["tracking", "chattering"]}
    whole = run_tune(from_dict(raw), tmp_path / "whole", scheduler=SYNCHRONOUS)
    half = run_tune(from_dict(copy.deepcopy(raw) | {"tune": {**raw["tune"], "trials": 4}}), tmp_path / "part",
                    scheduler=SYNCHRONOUS)
    assert half["trials"] == whole["trials"][:4]
    # the second generation lost, one trial of the first with its parts but not its result: resumed, the
    # tune runs the lost trials and recomputes the other from its parts, to the same study
    out = tmp_path / "whole"
    import shutil
    for n in range(4, 8):
        shutil.rmtree(out / "trials" / f"trial-{n:06d}")
    (out / "trials" / "trial-000001" / "result.json").unlink()
    (out / "results.json").unlink()
    again = run_tune(from_dict(raw), out, scheduler=SYNCHRONOUS)
    assert again["trials"] == whole["trials"] and again["resumed"] == 3 and again["evaluated"] == 5


def test_a_killed_tune_resumes_where_it_stopped_with_the_same_trials(tmp_path):
    """dftc tune on a LocalCluster, killed (SIGKILL) once its first trials are written, then run again:
    the trials, their results and the best equal an uninterrupted tune's in this process."""
    raw = cheap(trials=8, generation=4)
    path = tmp_path / "cheap.toml"
    from dftc.io.toml_out import dumps
    path.write_text(dumps(raw))
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "dftc", "tune", str(path), "--out", str(out), "--workers", "1", "--quiet"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 240
    while not list(out.glob("trials/trial-*/result.json")) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (out / "results.json").exists()          # killed before the end
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    whole = run_tune(from_dict(raw, str(path)), tmp_path / "whole", scheduler=SYNCHRONOUS)
    got = json.loads((out / "results.json").read_text())
    assert got["trials"] == whole["trials"] and got["best"] == whole["best"]
    assert len({r["number"] for r in got["trials"]}) == 8


def test_an_infeasible_trial_is_never_best(tmp_path):
    """k2 above about 550 diverges the loop: such trials are infeasible, told with a penalty, never best."""
    raw = cheap(sampler="random", trials=12, generation=6, params={"controller.k2": {"low": 100.0, "high": 10000.0}})
    res = run_tune(from_dict(raw), tmp_path / "t", scheduler=SYNCHRONOUS)
    bad = [r for r in res["trials"] if not r["feasible"]]
    assert bad and all(r["diverged"] > 0 for r in bad)
    assert res["best"]["feasible"] and res["best"]["diverged"] == 0
    assert all(r["values"][0] >= r["objective"] + 100.0 for r in bad)


def test_the_held_out_set_shares_no_seed_with_the_evaluation_set():
    raw = cheap()
    raw["held_out"] = {"seed": [1, 5]}
    with pytest.raises(ScenarioError, match=r"^held_out\.seed: shares seed 1 with the evaluation set"):
        from_dict(raw)
    raw["held_out"] = {"fault_onset": [1.2]}
    with pytest.raises(ScenarioError, match=r"^held_out\.seed: required"):
        from_dict(raw)
    t = from_dict(cheap())
    assert t.held_out.axes["seed"].grid() == (2,) and t.campaign.axes["seed"].grid() == (1,)


@pytest.mark.parametrize("params, message", [
    ({"controller.mu": {"low": 5.0}}, r"^tune\.params\.controller\.mu: give both low and high"),
    ({"controller.mu": {"low": 5.0, "high": 1.0}}, r"^tune\.params\.controller\.mu\.high: must be > low"),
    ({"controller.mu": {"low": -1.0, "high": 1.0, "log": True}}, r"^tune\.params\.controller\.mu\.log: a log range"),
    ({"controller.mu": {"low": -1.0, "high": 10.0}}, r"^tune\.params\.controller\.mu\.low: -1 is refused "
                                                     r"\(paper_config_a: controller\.mu: must be >= 0"),
    ({"observer.bandwidth": {"low": 10.0, "high": 3000.0}}, r"^tune\.params\.observer\.bandwidth\.high: 3000 is "
                                                             r"refused"),
    ({"seed": {}}, r"^tune\.params\.seed: 'seed' is set by the campaign's axes"),
    ({"simulation.dt": {"low": 1e-4, "high": 1e-3}}, r"^tune\.params\.simulation\.dt: the time grid is not tuned"),
    ({"controller.nope": {}}, r"^tune\.params\.controller\.nope: no declared range"),
    ({"controller.boundary_layer": {}}, r"^tune\.params\.controller\.boundary_layer: its value in "
                                        r"paper_config_a is 0, so its declared range gives no scale"),
])
def test_bad_ranges_are_one_line_errors_naming_the_field(params, message):
    raw = cheap(params=params)
    if "boundary_layer" in str(params):
        raw["axes"]["regime"] = ["paper"]        # the printed sgn: boundary layer 0
    with pytest.raises(ScenarioError, match=message):
        from_dict(raw)


def test_a_declared_range_is_a_decade_around_the_value_within_what_validation_accepts():
    t = from_dict(cheap(params={"controller.mu": {}, "observer.bandwidth": {}}))
    mu, bw = t.params
    assert (mu.low, mu.high, mu.log, mu.start) == (10.0, 1000.0, True, 100.0)    # the practical regime's 100
    # 300 x 10 is refused at a 1 kHz control period (bandwidth <= 1 / control_period): bisected to the bound
    assert bw.low == 30.0 and 999.999 < bw.high <= 1000.0


def test_outputs_best_toml_runs_and_a_trial_replays_bit_for_bit(tmp_path):
    res = run_tune(from_dict(cheap(trials=4)), tmp_path / "t", scheduler=SYNCHRONOUS)
    out = tmp_path / "t"
    for name in ("report.md", "results.json", "best.toml", "study.journal", "figures/history.png",
                 "figures/trade_off.png", "figures/held_out.png"):
        assert (out / name).is_file(), name
    best = tomllib.loads((out / "best.toml").read_text())
    assert best["controller"]["mu"] == res["best"]["params"]["controller.mu"]
    from dftc.io.scenario import load
    assert load(out / "best.toml").controller["mu"] == res["best"]["params"]["controller.mu"]
    n = res["best"]["number"]
    again = replay(out, n)
    assert again["mismatches"] == [] and again["objective"] == res["best"]["objective"]
    assert replay(out, "base", held_out=True)["mismatches"] == []
    import optuna
    from optuna.storages.journal import JournalFileBackend
    study = optuna.load_study(study_name="cheap",
                              storage=optuna.storages.JournalStorage(JournalFileBackend(str(out / "study.journal"))))
    assert [t.params for t in study.trials] == [r["params"] for r in res["trials"]]


def test_the_objective_does_not_depend_on_the_base_scenarios_record_every(tmp_path):
    from dftc.io.scenario import shipped
    from dftc.io.toml_out import dumps
    base = shipped("paper_config_a")
    results = []
    for every in (1, 10):
        given = dict(base.given)
        given["simulation"] = {**given["simulation"], "record_every": every}
        f = tmp_path / f"a{every}.toml"
        f.write_text(dumps(given))
        raw = cheap(trials=2, generation=2)
        raw["bases"] = [str(f)]
        results.append(run_tune(from_dict(raw, str(tmp_path / "x.toml")), tmp_path / f"t{every}",
                                scheduler=SYNCHRONOUS)["trials"])
    assert [r["terms"] for r in results[0]] == [r["terms"] for r in results[1]]


def test_a_tune_with_record_every_in_set_is_refused():
    raw = cheap()
    raw["set"]["simulation.record_every"] = 10
    with pytest.raises(ScenarioError, match=r"^set\.simulation\.record_every: a tune records every control sample"):
        from_dict(raw)


def test_the_command_line_refuses_bad_input_in_one_line_with_exit_2(tmp_path, capsys):
    from dftc.cli import main
    from dftc.io.toml_out import dumps
    bad = cheap()
    bad["tune"]["sampler"] = "grid"
    f = tmp_path / "bad.toml"
    f.write_text(dumps(bad))
    assert main(["tune", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("dftc: error: tune.sampler: must be one of 'tpe'")
    assert main(["tune", "replay", str(tmp_path), "3"]) == 2
    assert "holds no tune (no tune.json)" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["tune", "nope"])
    assert exc.value.code == 2 and "--out" in capsys.readouterr().err


def test_the_command_line_runs_a_tune_and_replays_a_trial(tmp_path, capsys):
    from dftc.cli import main
    from dftc.io.toml_out import dumps
    f = tmp_path / "t.toml"
    # mu drawn above the file's own 100 (so that no trial is the file's gains), away from the optimum near 80
    f.write_text(dumps(cheap(trials=2, generation=2, params={"controller.mu": {"low": 300.0, "high": 1000.0}})))
    out = tmp_path / "o"
    assert main(["tune", str(f), "--out", str(out), "--scheduler", "synchronous", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "cheap: 2 trials (0 found done, 2 run now)" in text
    res = json.loads((out / "results.json").read_text())
    # two trials do not beat the file's own gains (mu = 100, nearer the optimum): best.toml keeps them
    file_gains = res["file_gains"]["evaluation"]["objective"]
    assert file_gains < min(r["objective"] for r in res["trials"])
    assert res["best"]["number"] == "base" and "best: the file's own gains (no trial beat them)" in text
    assert "No trial beats the file's own gains" in (out / "report.md").read_text()
    from dftc.io.scenario import load
    assert load(out / "best.toml").controller["mu"] == 100.0
    assert main(["tune", "replay", str(out), "base"]) == 0
    assert "trial base: 2 runs reproduced bit for bit" in capsys.readouterr().out
    n = res["trials"][1]["number"]
    assert main(["tune", "replay", str(out), str(n)]) == 0
    assert f"trial {n}: 2 runs reproduced bit for bit" in capsys.readouterr().out
    other = cheap(trials=3, generation=2)
    f.write_text(dumps(other))
    assert main(["tune", str(f), "--out", str(out), "--scheduler", "synchronous", "--quiet"]) == 2
    assert "holds tune 'cheap'" in capsys.readouterr().err
