"""Hostile input is refused up front, in one line, before anything runs: file kinds and sizes,
nesting, integers and magnitudes, counts, steps and record memory, output folders; files are
written whole; a Scenario cannot be changed behind its validation."""
from __future__ import annotations

import copy
import importlib.metadata
import io
import json
import os
import time
from pathlib import Path

import numpy as np
import pytest

import dftc

from dftc import __version__
from dftc.io import atomic, schema
from dftc.engine import compile_notice, sim
from dftc._cache import engine_sources
from dftc.io.scenario import ScenarioError, from_dict, shipped

from helpers import run_main, setter as _set, shortened, to_toml


def raw_a() -> dict:
    return shipped("paper_config_a").to_dict()


def refused(raw) -> str:
    with pytest.raises(ScenarioError) as info:
        from_dict(raw)
    msg = str(info.value)
    assert msg and "\n" not in msg and len(msg) < 400, msg
    return msg


def cli_refuses(argv, capsys, needle: str) -> str:
    code, out, err = run_main(argv, capsys)
    assert code == 2, (code, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("dftc: error: ") and needle in lines[0], err
    assert "Traceback" not in err
    return lines[0]


# ----------------------------------------------------------------------------- files

def test_a_scenario_file_must_be_a_small_regular_utf8_file(tmp_path, capsys):
    cli_refuses(["validate", "/dev/zero"], capsys, "/dev/zero: not a regular file")
    cli_refuses(["validate", tmp_path], capsys, "not a regular file")
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)                           # opening it would block: it is refused before that
    cli_refuses(["validate", fifo], capsys, "not a regular file")
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * schema.MAX_FILE_BYTES + "\n")
    cli_refuses(["validate", big], capsys, f"bytes (allowed: at most {schema.MAX_FILE_BYTES})")
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"name = \"a\"\n\xff\xfe\x00")
    cli_refuses(["validate", binary], capsys, "not UTF-8 text")


@pytest.mark.parametrize("text, needle", [
    ("x = " + "[" * 10_000 + "]" * 10_000, "nested too deeply"),
    ("x = " + "9" * 5000, "not valid TOML"),                     # beyond tomllib's 4300 digits
    ("x = [[[[[[[[[[1]]]]]]]]]]", "nested deeper than 8 levels"),
    ("name = " + "1" + "0" * 400, "integer out of the 64-bit range"),
    ("name = 9223372036854775808", "integer out of the 64-bit range"),  # 2^63
])
def test_nesting_and_integers_beyond_the_schema_are_one_line_errors(tmp_path, capsys, text, needle):
    p = tmp_path / "s.toml"
    p.write_text(text + "\n")
    cli_refuses(["validate", p], capsys, needle)


def test_too_many_values_are_refused_before_they_are_walked():
    raw = raw_a()
    raw["trajectory"][0]["sin"] = [[0.0, 1.0]] * 100_000       # 300 000 values: refused before the terms
    assert "more than 200000 values" in refused(raw)


# ----------------------------------------------------------------------------- numbers and counts

@pytest.mark.parametrize("change, needle", [
    (_set(("controller", "rho2"), 10 ** 400), "controller.rho2: integer out of the 64-bit range, got 401 digits"),
    (_set(("robot", "joints", 0, "gear_ratio"), 1e200), "robot.joints[0].gear_ratio: must be <= 100000"),
    (_set(("robot", "joints", 0, "rotor_inertia"), 1e200), "robot.joints[0].rotor_inertia: must be <= 100"),
    (_set(("faults", 0, "onset"), 1e15), "faults[0].onset: must be <= 3600"),
    (_set(("faults", 0, "onset"), 25.0), "faults[0].onset: must be before the end of the run"),
    (_set(("faults", 0, "onset"), 20.0), "faults[0].onset: must be before the end of the run"),
    (_set(("faults", 0, "kind"), ["bias"]), "faults[0].kind: must be one of"),
    (_set(("faults", 0, "joint"), [1]), "faults[0].joint: expected an integer"),
    (_set(("name",), "a" * 201), "name: at most 200 characters"),
    (_set(("name",), "caf\u00e9"), "name: use ASCII letters"),
    (_set(("simulation", "duration"), 5e-5), "simulation.duration: must be a whole multiple of dt"),
    (_set(("simulation", "dt"), 1e-4), None),
    (_set(("observer", "kappa1"), 1e300), "observer.kappa1: must be <= 1e+12"),
    (_set(("networks", "f", "width"), 1e-300), "networks.f.width: must be >= 1e-06"),
    (_set(("trajectory", 0, "cos"), [[0.1, 1.0]] * 65), "trajectory[0].cos: at most 64 terms"),
    (_set(("faults",), [{"joint": 1, "onset": 1.0, "kind": "bias", "value": 1.0}] * 65), "faults: at most 64"),
    (_set(("simulation", "q0"), [0.0, float("nan")]), "simulation.q0[1]: expected a finite number"),
])
def test_numbers_and_counts_beyond_their_ranges(change, needle):
    raw = raw_a()
    change(raw)
    if needle is None:
        from_dict(raw)
    else:
        assert needle in refused(raw)


def test_a_run_shorter_than_one_control_period_is_refused():
    raw = raw_a()
    raw["faults"] = []
    raw["simulation"].update(duration=1e-4, control_period=2e-4)
    assert "simulation.duration: must be at least one control period" in refused(raw)
    raw["simulation"]["duration"] = 2e-4
    tr = sim.simulate(from_dict(raw))
    assert tr.completed and tr.steps == 2 and tr.t.size == 1


def test_record_memory_is_the_formula_and_is_checked_against_its_limit():
    sc = shortened(shipped("paper_config_b"), 0.5)
    b = sim.build(sc)
    rec_t, rec = sim.record_buffers(b)
    n_rec = schema.recording(sc.simulation)[3]
    assert n_rec == 5000 and rec_t.nbytes + rec.nbytes == schema.record_bytes(4, n_rec) == 8 * (19 * 4 + 1) * 5000
    raw = raw_a()                             # 2e8 steps, every sample kept: 29 GiB
    raw["faults"] = []
    raw["simulation"].update(dt=1e-5, control_period=1e-5, duration=2000.0, max_samples=100_000_000)
    del raw["simulation"]["record_every"]
    msg = refused(raw)
    assert "simulation.max_record_mb: the record buffer needs 2.975e+04 MiB" in msg and "limit 1024" in msg
    raw["simulation"]["max_record_mb"] = 30000.0   # the limit is the user's to raise
    assert from_dict(raw).simulation["max_record_mb"] == 30000.0


def test_a_batch_checks_its_runs_record_memory_together():
    from dftc.engine.batch import BatchError, simulate_many
    sc = shortened(shipped("paper_config_a"), 1.0).replace("simulation.max_record_mb", 10.0)
    # 10 000 samples of 2 joints: 2.975 MiB a run, 3 runs 8.93 MiB, 4 runs 11.9 MiB
    runs = [sc.replace("name", f"r{k}") for k in range(4)]
    with pytest.raises(BatchError, match=r"scenarios\[0\].simulation.max_record_mb: a batch of 4 runs records "
                                         r"11.9 MiB, more than its limit 10;"):
        simulate_many(runs)


# ----------------------------------------------------------------------------- the command line

def test_version_licence_and_shipped_names(capsys):
    code, out, _ = run_main(["--version"], capsys)
    assert code == 0 and out.strip() == f"dftc {__version__}" == f"dftc {importlib.metadata.version('dftc')}"
    files = importlib.metadata.metadata("dftc").get_all("License-File") or []
    assert "LICENSE" in [Path(f).name for f in files]
    assert (Path(__file__).resolve().parents[1] / "LICENSE").read_text().startswith("BSD 3-Clause License")
    line = cli_refuses(["run", "paper_config_c"], capsys, "'paper_config_c' is neither a file nor a shipped scenario")
    assert "paper_config_a, paper_config_b" in line


@pytest.mark.parametrize("threads", ["0", "-1", "1000"])
def test_threads_are_checked_for_one_file_too(tmp_path, capsys, threads):
    cli_refuses(["run", "paper_config_a", "--threads", threads, "--out", tmp_path], capsys,
                "threads: must be a whole number in [1, ")
    assert not any(tmp_path.iterdir())


def test_output_folders_are_checked_before_anything_runs(tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("")
    cli_refuses(["run", "paper_config_a", "--out", afile], capsys, f"--out: {str(afile)!r} exists and is not a folder")
    cli_refuses(["run", "paper_config_a", "--out", afile / "sub"], capsys, "--out: cannot write into")
    cli_refuses(["run", "paper_config_a", "--out", "/proc/dftc"], capsys, "--out: cannot write into '/proc/dftc'")
    cli_refuses(["compare", "paper_config_a", "--out", afile], capsys, "--out:")
    cli_refuses(["reproduce", "--out", tmp_path / "r", "--docs", afile], capsys, "--docs:")
    cli_refuses(["run", "paper_config_a", "--out", tmp_path / ("x" * 300)], capsys, "--out: cannot write into")


# ----------------------------------------------------------------------------- atomic files

def test_an_interrupted_write_leaves_the_previous_file_and_no_debris(tmp_path):
    target = tmp_path / "metrics.json"
    atomic.write_text(target, "old\n")
    with pytest.raises(RuntimeError):
        with atomic.replacing(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("interrupted")
    assert target.read_text() == "old\n" and sorted(p.name for p in tmp_path.iterdir()) == ["metrics.json"]
    atomic.write_text(target, "new\n")
    assert target.read_text() == "new\n" and oct(target.stat().st_mode & 0o777) == oct(0o666 & ~atomic._UMASK)


def test_a_run_whose_trace_cannot_be_saved_keeps_no_torn_files(tmp_path, monkeypatch):
    from dftc.studies import outputs
    from dftc.io.trace import Trace
    tr = sim.simulate(shortened(shipped("paper_config_a"), 0.01))
    outputs.write_run(tr, tmp_path, figures=False)
    before = {p.name: p.read_bytes() for p in (tmp_path / tr.scenario).iterdir()}

    def broken(self, path):
        Path(path).write_bytes(b"PK\x03\x04 torn")
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(Trace, "save", broken)
    with pytest.raises(OSError):
        outputs.write_run(tr, tmp_path, figures=False)
    after = {p.name: p.read_bytes() for p in (tmp_path / tr.scenario).iterdir()}
    assert after == before


# ----------------------------------------------------------------------------- a read-only scenario

def test_a_scenario_cannot_be_changed_behind_its_validation():
    sc = shipped("paper_config_a")
    for change in (lambda: sc.controller.__setitem__("rho2", -5.0), lambda: sc.faults[0].update(expression="100"),
                   lambda: sc.trajectory[0]["cos"].append([1.0, 1.0]), lambda: sc.simulation.pop("dt"),
                   lambda: sc.joints[0]["friction"].clear(), lambda: setattr(sc, "name", "b")):
        with pytest.raises((TypeError, AttributeError)):
            change()
    assert sc == shipped("paper_config_a")
    with pytest.raises(ScenarioError, match="controller.rho2: must be >= 0, got -5"):
        sc.replace("controller.rho2", -5.0)
    with pytest.raises(ScenarioError, match=r"replace: faults\[3\]: no entry 3"):
        sc.replace("faults[3].onset", 1.0)
    plain = copy.deepcopy(sc.controller)
    plain["rho2"] = 1.0                       # a deep copy is the caller's to change
    assert sc.controller["rho2"] == 200.0 and json.loads(json.dumps(sc.controller)) == plain | {"rho2": 200.0}


def test_what_runs_is_what_the_scenario_says():
    base = shortened(shipped("paper_config_a"), 0.05, onset=0.02)
    hundred = base.replace("faults[0].expression", "100")
    tr = sim.simulate(hundred)
    after = np.arange(tr.t.size) >= 200          # the onset step, 0.02 s / 1e-4 s
    np.testing.assert_allclose(tr.f_a[after, 0], 100.0, rtol=1e-12)   # (u + 100) - u, rounded
    assert np.all(tr.f_a[~after, 0] == 0.0)
    assert hundred.programs[0].evaluate(0.0, 0.0, 0.0, 0.0) == 100.0
    k2 = base.replace("controller.k2", 50.0)
    assert sim.build(k2).params[:, sim.L.K2].tolist() == [50.0, 50.0]
    written = base.replace("controller.regime", "practical")   # the file writes rho2 = 200: it stays
    assert written.controller["rho2"] == 200.0 and written.controller["boundary_layer"] == 0.0
    practical = base.replace("controller", {"regime": "practical"})   # the preset fills what is not written
    assert practical.controller["rho2"] == 5.0 and practical.controller["mu"] == 100.0
    assert practical.replace("controller.regime", "paper").controller["rho2"] == 200.0   # the default again


def test_a_scenario_pickles_and_stays_read_only():
    import pickle
    sc = shipped("paper_config_b")
    again = pickle.loads(pickle.dumps(sc))
    assert again == sc and again.programs[0].text == sc.programs[0].text
    with pytest.raises(TypeError):
        again.controller["mu"] = 1.0


# ----------------------------------------------------------------------------- compiling

def test_the_compile_notice_speaks_only_when_a_call_is_slow(monkeypatch):
    monkeypatch.setattr(compile_notice, "AFTER", 0.02)
    quiet = io.StringIO()
    with compile_notice.compiling("x", stream=quiet):
        pass
    time.sleep(0.1)
    assert quiet.getvalue() == ""
    loud = io.StringIO()
    with compile_notice.compiling("serial-chain arms", stream=loud):
        deadline = time.monotonic() + 10.0
        while not loud.getvalue() and time.monotonic() < deadline:
            time.sleep(0.01)
    lines = loud.getvalue().splitlines()
    assert len(lines) == 1 and lines[0].startswith("dftc: compiling the engine for serial-chain arms (about ")


def test_the_engine_cache_is_keyed_by_the_engine_sources_only():
    """Files that define compiled functions import only each other (constants included), so the cache
    key covers everything compiled code reads, and an edit elsewhere loads the engine from disk."""
    import ast
    root = Path(dftc.__file__).resolve().parent
    engine = {p.relative_to(root).as_posix() for p in engine_sources()}
    assert {"engine/loop.py", "components/dsmo.py", "components/dual_loop.py", "components/faults.py", "robot/chain.py", "engine/layout.py"} <= engine
    assert not engine & {"cli.py", "io/scenario.py", "io/schema.py", "analysis/metrics.py", "figures/plots.py", "engine/sim.py", "studies/compare.py"}
    python_only = {"robot/config_b.py",        # builds a Chain in Python; no compiled code reads it
                   "components/declare.py",    # the declarations' classes; compiled code reads their values only
                   "components/checks.py"}     # what registering reads in a step's bytecode; nothing compiled reads it
    for rel in engine:
        tree = ast.parse((root / rel).read_text())
        for node in ast.walk(tree):
            absolute = isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith("dftc.")
            if isinstance(node, ast.ImportFrom) and (node.level > 0 or absolute):
                base = (root / rel).parent
                for _ in range(node.level - 1):
                    base = base.parent
                if absolute:
                    base, node.module = root, node.module[len("dftc."):]
                target = (base / (node.module or "").replace(".", "/"))
                for mod in ([target.with_suffix(".py")] if node.module else
                            [base / f"{a.name}.py" for a in node.names]):
                    name = mod.relative_to(root).as_posix()
                    if mod.exists():
                        assert name in engine | python_only, f"{rel} imports {name}, outside the cache key"


def test_the_readme_states_the_limits_the_schema_checks():
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    table = readme[readme.index("### Limits"):readme.index("### From Python")]
    assert schema.MAX_FILE_BYTES == 2 ** 20 and "at most 1 MiB" in table
    for value, words in [(schema.MAX_DEPTH, "nested at most {} deep"), (schema.MAX_NODES, "at most {:,} values"),
                         (schema.MAX_STRING, "strings of at most {:,} characters"),
                         (schema.MAX_JOINTS, "at most {} joints"), (schema.MAX_MODULES, "{} modules"),
                         (schema.MAX_FAULTS, "{} faults"), (schema.MAX_TERMS, "{} `cos` and"),
                         (schema.MAX_NAME, "at most {} ASCII"), (schema.MAX_STEPS, "at most {:.0e} steps"),
                         (schema.MAX_MAGNITUDE, "within ±{:.0e}"),
                         (schema.SIMULATION["max_record_mb"][1], "`simulation.max_record_mb` ({:g} MiB")]:
        text = words.format(value).replace(",", " ").replace("e+0", "e").replace("e+", "e")
        assert text in table, text
    flat_ = " ".join(readme.split())       # the record memory README quotes is the formula's
    mib = lambda n, samples: f"{schema.record_bytes(n, samples) / 2 ** 20:.0f} MiB"  # noqa: E731
    assert (f"{schema.record_bytes(2, 1)} bytes per sample for a 2-joint arm, "
            f"{mib(2, schema.SIMULATION['max_samples'][1])} at the default bound") in flat_
    assert f"(200 000 samples: {mib(2, 200_000)} for A, {mib(4, 200_000)} for the 4-joint B)" in flat_
    from dftc.io import realism
    assert schema.MAX_SEED == 2 ** 63 - 1 and "`seed` in [0, 2⁶³ − 1]" in table
    assert schema.MAX_RUN == 2 ** 32 - 1 and "`run` in [0, 2³² − 1]" in table
    delay_check, _ = realism.SENSORS_JOINT["delay"]
    delay_check("sensors.delay", 1000)
    with pytest.raises(ScenarioError, match="sensors.delay: must be an integer in \\[0, 1000\\]"):
        delay_check("sensors.delay", 1001)
    assert "`sensors.delay` at most 1000 samples" in table
    calib, _ = schema.FDI["calibration_runs"]
    with pytest.raises(ScenarioError, match="\\[1, 100\\]"):
        calib("fdi.calibration_runs", 101)
    assert "`fdi.calibration_runs` at most 100" in table
    for key in ("mass", "inertia", "rotor_inertia", "friction"):
        check, _ = realism.UNCERTAINTY_JOINT[key]
        spread, _ = realism.UNCERTAINTY_JOINT[f"{key}_spread"]
        assert check("k", -0.9) == -0.9 and check("k", 10.0) == 10.0 and spread("k", 0.9) == 0.9
        with pytest.raises(ScenarioError):
            check("k", 10.5)
        with pytest.raises(ScenarioError):
            spread("k", 0.95)
    assert "relative model errors in [−0.9, 10] and spreads in [0, 0.9]" in table
    from dftc.figures import plots
    flat = " ".join(readme.split())
    assert (f"A figure shows at most {plots.MAX_ROWS} joints (the faulty ones first) and {plots.MAX_ONSETS} "
            f"fault onsets per plot") in flat and f"Values beyond ±{plots.DISPLAY_LIMIT:.0e}".replace("e+0", "e") in flat


def test_a_name_without_room_for_its_derived_names_is_refused_before_any_folder(tmp_path, capsys):
    """compare's variants append up to 50 characters (README), the fault-free twin 8: a scenario
    name of MAX_NAME - 49 characters runs `dftc run` but not `dftc compare`."""
    from dftc.studies.compare import check
    from dftc.studies.compare import variants as plan
    from dftc.studies.regimes import variant_name
    longest = max(len(variant_name("", *v, faults=False)) for v in plan())
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    assert longest == 50 and f"variant names add up to {longest})" in readme
    sc = shortened(shipped("paper_config_a"), 0.01, onset=0.005).replace("name", "a" * (schema.MAX_NAME - 49))
    with pytest.raises(ScenarioError, match=rf"name: at most {schema.MAX_NAME - 50} characters here \('__"):
        check(sc)
    check(sc.replace("name", "a" * (schema.MAX_NAME - 50)))
    p = tmp_path / "long.toml"
    p.write_text(to_toml(sc.to_dict()))
    cli_refuses(["compare", p, "--out", tmp_path / "cmp"], capsys, f"at most {schema.MAX_NAME - 50} characters")
    assert not (tmp_path / "cmp").exists()
    twin = sc.replace("name", "b" * (schema.MAX_NAME - 7))
    p.write_text(to_toml(twin.to_dict()))
    cli_refuses(["run", p, "--out", tmp_path / "run"], capsys, f"at most {schema.MAX_NAME - 8} characters here")
    assert not (tmp_path / "run").exists()


def test_the_comparison_figure_draws_at_most_max_rows_faulty_joints(tmp_path):
    from dftc.figures import plots
    from dftc.figures.comparison_plot import plot_comparison, reduce_curve
    import matplotlib.pyplot as plt
    t = np.linspace(0.0, 3.0, 301)
    onsets = {j: 1.0 for j in range(1, 65)}
    curve = reduce_curve(t, 1e-3 * np.sin(t), np.where(np.abs(t - 2.0) < 0.1, 1e7, np.cos(t)), True)
    assert np.nanmax(curve["u"][2]) <= 1.0       # beyond DISPLAY_LIMIT: not drawn
    seen = {}
    real = plt.Figure.savefig

    def spy(fig, *args, **kw):
        seen["axes"] = len(fig.axes)
        seen["title"] = fig._suptitle.get_text()
        return real(fig, *args, **kw)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(plt.Figure, "savefig", spy)
        plot_comparison([("dftc", {j: curve for j in onsets})], "many", onsets, "local", tmp_path / "c.png")
    assert seen["axes"] == 2 * plots.MAX_ROWS and f"(the first {plots.MAX_ROWS} of 64)" in seen["title"]


def test_an_interrupted_command_exits_130_and_leaves_only_whole_files(tmp_path, capsys, monkeypatch):
    from dftc.studies import outputs
    real = outputs.write_run
    calls = []

    def interrupted(trace, out_dir, **kw):         # the first run is written, then Ctrl-C
        if calls:
            raise KeyboardInterrupt
        calls.append(trace.scenario)
        return real(trace, out_dir, **kw)
    monkeypatch.setattr(outputs, "write_run", interrupted)
    a = shortened(shipped("paper_config_a"), 0.01).replace("name", "first")
    files = []
    for sc in (a, a.replace("name", "second")):
        p = tmp_path / f"{sc.name}.toml"
        p.write_text(to_toml(sc.to_dict()))
        files.append(p)
    code, out, err = run_main(["run", *files, "--out", tmp_path / "out", "--no-figures"], capsys)
    assert code == 130 and err.strip() == "dftc: interrupted; every file written so far is complete"
    assert sorted(p.name for p in (tmp_path / "out" / "first").iterdir()) == ["metrics.json", "trace.npz"]
    assert not any((tmp_path / "out" / "second").iterdir())      # made before the runs, never written
