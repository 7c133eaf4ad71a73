"""Batch runs: bit-identical to single runs, compatibility checks, bounded recording."""
import numpy as np
import pytest

from dftc.io import scenario
from dftc.engine import sim
from dftc.engine.batch import BatchError, simulate_many
from dftc.cli import main

from helpers import shortened, to_toml


def _variant(base, k, **sim_overrides):
    d = base.to_dict()
    d["name"] = f"variant_{k}"
    d["faults"][0]["onset"] = 0.05 + 0.03 * k
    d["faults"][0]["expression"] = ["8", "3*sin(20*t)", "min(40*tau, 5)", "0.5*dq"][k % 4]
    d["simulation"].update(sim_overrides)
    return scenario.from_dict(d)


@pytest.mark.parametrize("name", ["paper_config_a", "paper_config_b"])
def test_batch_is_bit_identical_to_single_runs(name):
    base = shortened(scenario.shipped(name), 0.2, onset=0.1)
    scs = [_variant(base, k) for k in range(3)]
    d = scs[2].to_dict()
    d["faults"] = []                       # a run with no fault in the same batch
    d["name"] = "no_fault"
    scs.append(scenario.from_dict(d))
    for threads in (1, 2):
        batch = simulate_many(scs, threads=threads)
        for sc, tb in zip(scs, batch):
            ts = sim.simulate(sc)
            assert tb.completed and tb.steps == ts.steps == 2000
            assert np.array_equal(tb.t, ts.t)
            for key in ts.signals:
                assert np.array_equal(tb.signals[key], ts.signals[key], equal_nan=True), (sc.name, key)
    # the runs really differ: the fault estimates follow their own faults
    assert not np.array_equal(batch[0].f_a, batch[1].f_a)


def test_batch_keeps_a_diverging_run_apart():
    base = shortened(scenario.shipped("paper_config_a"), 0.3, onset=0.1)
    bad = base.to_dict()
    bad["name"] = "diverges"
    bad["faults"][0].update(onset=0.1, expression="1e9")
    scs = [_variant(base, 0), scenario.from_dict(bad)]
    good, diverged = simulate_many(scs, threads=2)
    alone = sim.simulate(scs[1])
    assert good.completed and not diverged.completed
    assert diverged.steps == alone.steps and diverged.steps < 3000
    assert diverged.message == alone.message and "joint" in diverged.message
    assert np.array_equal(diverged.q, alone.q)


def test_incompatible_batches_are_refused_naming_the_field():
    a = shortened(scenario.shipped("paper_config_a"), 0.1)
    with pytest.raises(BatchError, match=r"scenarios\[1\].simulation.dt"):
        simulate_many([a, a.with_simulation(dt=5e-5, control_period=1e-4)])
    with pytest.raises(BatchError, match=r"scenarios\[1\].robot: one batch runs one arm"):
        simulate_many([a, shortened(scenario.shipped("paper_config_b"), 0.1)])
    with pytest.raises(BatchError, match="at least one"):
        simulate_many([])


def test_cli_runs_several_files_as_a_batch(tmp_path, capsys):
    base = shortened(scenario.shipped("paper_config_a"), 0.1, onset=0.02)
    files = []
    for k in range(2):
        d = _variant(base, k).to_dict()
        path = tmp_path / f"v{k}.toml"
        path.write_text(to_toml(d))
        files.append(str(path))
    assert main(["run", *files, "--out", str(tmp_path / "out"), "--no-figures", "--threads", "2"]) == 0
    assert "batch of 4 runs (2 fault-free twins for detection)" in capsys.readouterr().out
    for k in range(2):
        assert (tmp_path / "out" / f"variant_{k}" / "metrics.json").exists()
    assert main(["run", files[0], files[0], "--out", str(tmp_path / "o2")]) == 2
    assert "used twice" in capsys.readouterr().err
    assert main(["run", files[0], files[1], "--threads", "0"]) == 2
    assert "threads: must be a whole number in [1," in capsys.readouterr().err
    assert main(["run", files[0], files[1], "--threads", "999"]) == 2
    assert "got 999" in capsys.readouterr().err


def test_recording_is_bounded_by_default():
    d = shortened(scenario.shipped("paper_config_a"), 1.0).to_dict()
    del d["simulation"]["record_every"]
    d["simulation"]["max_samples"] = 1000
    tr = sim.simulate(scenario.from_dict(d))
    assert len(tr.t) == 1000 and tr.record_period == pytest.approx(1e-3)
    np.testing.assert_allclose(np.diff(tr.t), 1e-3, rtol=1e-9)
    d["simulation"]["record_every"] = 4           # an explicit choice wins over the bound
    tr = sim.simulate(scenario.from_dict(d))
    assert len(tr.t) == 2500 and tr.record_period == pytest.approx(4e-4)
