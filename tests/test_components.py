"""User components (examples/): declared, registered, compiled into the loop, run everywhere.

The three example plugins (a super-twisting controller, a nonlinear disturbance observer, a
dead-zone fault) are loaded once for this module, inside registry.isolated(). The same three, in
the same order, are given to the command-line runs, so every process serves one registered set
and compiles it once. Each component is checked against a second implementation: its law written
out in plain Python and replayed on the signals the run recorded.
"""
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numba import njit

import dftc
from dftc.components import registry
from dftc.components.declare import DeclarationError
from dftc.components.local_model import M_NOM, friction, gravity
from dftc.engine import layout as L
from dftc.engine.build import build
from dftc.engine.generate import loops
from dftc.engine.trajectory import reference

ROOT = Path(__file__).resolve().parents[1]
PLUGINS = [str(ROOT / "examples" / f) for f in ("super_twisting.py", "disturbance_observer.py", "dead_zone.py")]
FAULT = [{"joint": 1, "onset": 0.5, "kind": "bias", "value": 10.0}]


@pytest.fixture(scope="module")
def plugins():
    with registry.isolated():
        for ref in PLUGINS:
            registry.load_plugin(ref)
        yield


def _scenario(controller="super_twisting", observer="local", faults=FAULT, duration=2.0, **changes):
    return dftc.load("paper_config_a").replace({
        "controller.kind": controller, "observer.level": observer, "faults": faults,
        "simulation.duration": duration, "simulation.record_every": 1, **changes})


def _model_rows(sc):
    b = build(sc)
    return b, [b.params[i][L.MODEL_START:L.MODEL_END] for i in range(b.plant.n)]


def _refs(b, t, i):
    terms, counts, offsets = b.trajectory
    return np.array([reference(terms, counts, offsets, i, x) for x in t])


def _cli(*args, **kw):
    plug = [a for ref in PLUGINS for a in ("--plugin", ref)]
    return subprocess.run([sys.executable, "-m", "dftc", *plug, *args], capture_output=True, text=True,
                          timeout=600, cwd=kw.get("cwd"))


# ----------------------------------------------------------------------------- declarations

@pytest.mark.parametrize("change, needle", [
    (dict(name="Bad-Name"), "a name is lower-case"),
    (dict(kind="sensor"), "kind 'sensor' is not one of observer, controller, fault"),
    (dict(step=lambda *a: 0.0), "step must be a numba @njit function"),
    (dict(params=(dftc.Param("a", 2.0, "doc", lo=0.0, hi=1.0),)), "the default 2.0 is outside its own range"),
    (dict(params=(dftc.Param("a", 0.5, "doc"), dftc.Param("a", 0.5, "doc"))), "a parameter is declared twice"),
    (dict(params=(dftc.Param("a", 0.5, ""),)), "give it a one-line doc"),
    (dict(states=("v", "v")), "states are distinct names"),
    (dict(weights=("h",)), "weights are distinct networks of f, g, p_observer, p_controller"),
    (dict(initial={"w": 1.0}), "initial maps its states"),
    (dict(records={"x1hat": "v"}), "records maps recorded signals"),
    (dict(centre="torque"), "only the built-in centralized components"),
    (dict(beside=("local",)), "only an observer runs others beside it"),
    (dict(table="controller"), "own table components.<name>"),
])
def test_a_declaration_is_refused_naming_what_is_wrong(change, needle):
    smc = registry.get("controller", "smc")
    fields = dict(name="my_smc", kind="controller", step=smc.step, params=(dftc.Param("gain", 1.0, "doc"),),
                  states=("v",), doc="x")
    fields.update(change)
    with pytest.raises(DeclarationError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        registry.register(dftc.Component(**fields))
    assert fields["name"] not in registry.names("controller")


@njit(cache=True)
def _allocating_step(p, x, w, s, m, b, Ts):
    e = np.zeros(2)
    e[0] = s.qd - s.q
    e[1] = s.dqd - s.dq
    return p[0] * e[0] + p[1] * e[1]


def test_a_step_that_allocates_is_found_and_compiles_the_loop_with_reference_counts(plugins):
    """The loop runs without numba's reference counting unless a step needs it (generate._allocates)."""
    from dftc.engine.generate import _allocates
    pd = dftc.Component(name="pd_alloc", kind="controller", step=_allocating_step, doc="a PD on a work array",
                        params=(dftc.Param("kp", 1.0, "kp"), dftc.Param("kd", 1.0, "kd")))
    assert _allocates(pd)
    assert [c.name for c in registry.components() if _allocates(c)] == []       # the built-ins and the examples


def test_the_builtins_keep_their_codes_and_a_name_is_taken_once(plugins):
    assert registry.names("observer") == ("local", "torque_sensor", "model_based", "momentum", "truth",
                                          "disturbance_observer")
    assert registry.names("controller") == ("dftc", "pid", "computed_torque", "smc", "super_twisting")
    assert registry.names("fault")[-1] == "dead_zone" and registry.code("fault", "expression") == 0
    st = registry.get("controller", "super_twisting")
    with pytest.raises(DeclarationError, match="registered already"):
        registry.register(dftc.Component(name="super_twisting", kind="controller", step=st.step, doc="x"))
    with pytest.raises(DeclarationError, match="'pid' is a built-in controller's name; pick another"):
        registry.register(dftc.Component(name="pid", kind="controller", step=st.step, doc="x"), replace=True)
    with pytest.raises(DeclarationError, match="not a registered user component"):
        registry.unregister("controller", "pid")


def test_user_blocks_follow_the_builtins_whose_columns_do_not_move(plugins):
    lay = loops().layout
    assert lay.params["observer", "local"][0] == L.KAPPA1 and lay.params["controller", "dftc"][0] == L.K1
    assert lay.params["controller", "pid"][0] == L.PID_KP and lay.states["controller", "dftc"][0] == L.INT_EP
    start = min(lay.params["observer", "disturbance_observer"][0], lay.params["controller", "super_twisting"][0])
    assert start == L.N_PARAMS and lay.n_params == L.N_PARAMS + 1 + 4
    assert lay.state_column("controller", "super_twisting", "v") >= L.STATE_START
    assert lay.weight_start == L.WEIGHTS + 2     # the two user states; neither learns RBF weights


def test_a_registered_set_has_its_own_key_and_the_builtins_come_back(plugins):
    key = registry.key()
    with registry.isolated():
        registry.unregister("fault", "dead_zone")
        assert registry.key() != key and "dead_zone" not in registry.names("fault")
    assert registry.key() == key


# ----------------------------------------------------------------------------- in the loop

def test_super_twisting_runs_its_law_on_the_joints_own_signals(plugins):
    """The recorded command equals the law written out in Python on the recorded signals:
    u = M (ddq_d + lambda de + alpha |s|^1/2 sgn s + v) + G + F - f_hat, v' = beta sgn s."""
    sc = _scenario(**{"components.super_twisting.alpha": 40.0})
    tr = dftc.simulate(sc)
    assert tr.completed
    b, models = _model_rows(sc)
    p = sc.components["super_twisting"]
    Ts = sc.simulation["control_period"]
    s = tr.signals
    for i in range(2):
        ref = _refs(b, tr.t, i)
        m = models[i]
        v, u = 0.0, np.zeros(tr.t.size)
        for k in range(tr.t.size):
            q, dq = s["q_sensed"][k, i], s["dq_sensed"][k, i]
            e, de = ref[k, 0] - q, ref[k, 1] - dq
            sv = de + p["lambda"] * e
            u[k] = (m[M_NOM] * (ref[k, 2] + p["lambda"] * de + p["alpha"] * math.sqrt(abs(sv)) * np.sign(sv) + v)
                    + gravity(m, q) + friction(m, q, dq) - s["f_a_hat"][k, i])
            v += Ts * p["beta"] * np.sign(sv)
        np.testing.assert_allclose(s["u"][:, i], u, rtol=1e-12, atol=1e-9)
    m = dftc.metrics(tr)["joints"]
    assert max(j["tracking_rmse_post"] for j in m) < 1e-4       # measured 1.2e-6 and 5e-6 rad


def test_disturbance_observer_runs_its_law_and_estimates_fault_minus_coupling(plugins):
    """d_hat = z + L M dq with z' = -L d_hat - L (u - G - F), replayed on the recorded signals; in
    closed loop (the smooth super-twisting torque) it is d = f_a - Z_i, what the module's model
    M ddq + G + F = u + d leaves out, through a first-order lag of bandwidth L.

    Measured over [1, 2] s against that lag of the recorded f_a - Z: 0.0062 and 0.0023 N m RMS on a
    10 N m fault (the recorded d is the sample's, the observer sees the period's mean)."""
    sc = _scenario(observer="disturbance_observer")
    tr = dftc.simulate(sc)
    assert tr.completed
    _, models = _model_rows(sc)
    lam = sc.components["disturbance_observer"]["bandwidth"]
    Ts = sc.simulation["control_period"]
    s = tr.signals
    for i in range(2):
        m = models[i]
        z = np.nan
        d = np.zeros(tr.t.size)
        for k in range(tr.t.size):
            q, dq = s["q_sensed"][k, i], s["dq_sensed"][k, i]
            if z != z:
                z = -lam * m[M_NOM] * dq
            d[k] = z + lam * m[M_NOM] * dq
            z += Ts * (-lam * d[k] - lam * (s["u"][k, i] - gravity(m, q) - friction(m, q, dq)))
        np.testing.assert_allclose(s["f_a_hat"][:, i], d, rtol=1e-12, atol=1e-9)
    d = s["f_a"] - s["coupling"]
    lagged = np.zeros_like(d)
    for k in range(1, d.shape[0]):
        lagged[k] = lagged[k - 1] + Ts * lam * (d[k - 1] - lagged[k - 1])
    late = tr.t >= 1.0
    rms = np.sqrt(np.mean((s["f_a_hat"][late] - lagged[late]) ** 2, axis=0))
    assert rms.max() < 0.03, rms
    assert abs(np.mean(s["f_a_hat"][late, 0] - s["f_a_hat"][late, 1]) - 10.0) < 3.0   # the fault is joint 1's


def test_a_dead_zone_fault_delivers_nothing_inside_its_width(plugins):
    width = 5.0
    sc = _scenario(faults=[{"joint": 2, "onset": 0.5, "kind": "dead_zone", "width": width}])
    tr = dftc.simulate(sc)
    assert tr.completed
    u, fa = tr.signals["u_actuator"][:, 1], tr.signals["f_a"][:, 1]
    after = tr.t >= 0.5
    want = np.where(np.abs(u) <= width, -u, -width * np.sign(u))
    np.testing.assert_allclose(fa[after], want[after], rtol=0, atol=1e-9)
    assert np.all(fa[~after] == 0.0) and np.any(np.abs(u[after]) > width) and np.any(np.abs(u[after]) < width)


def test_a_batch_of_user_components_equals_each_run_alone(plugins):
    scs = [_scenario(), _scenario(observer="disturbance_observer"),
           _scenario(controller="dftc", observer="disturbance_observer", name="b3")]
    many = dftc.simulate_many(scs, threads=2)
    for sc, tr in zip(scs, many):
        one = dftc.simulate(sc)
        for k, v in one.signals.items():
            assert np.array_equal(v, tr.signals[k], equal_nan=True), k


def test_a_bad_parameter_is_refused_in_one_line(plugins):
    with pytest.raises(dftc.ScenarioError, match=r"components.super_twisting.alpha: must be <= 1e\+06, got 1e\+09"):
        _scenario(**{"components.super_twisting.alpha": 1e9})
    with pytest.raises(dftc.ScenarioError, match="components.super_twisting.gamma: unknown key"):
        _scenario(**{"components.super_twisting.gamma": 1.0})
    with pytest.raises(dftc.ScenarioError, match=r"^faults\[0\]\.width: required field is missing$"):
        _scenario(faults=[{"joint": 1, "onset": 0.5, "kind": "dead_zone"}])


# ----------------------------------------------------------------------------- everywhere else

def _file(tmp_path, name, controller, observer, extra=""):
    path = tmp_path / f"{name}.toml"
    path.write_text(f'''name = "{name}"
[robot]
model = "config_a"
[[trajectory]]
sin = [[1.0, 1.0]]
[[trajectory]]
cos = [[1.0, 1.0]]
offset = -1.0
[[faults]]
joint = 1
onset = 0.6
kind = "bias"
value = 8.0
[simulation]
duration = 1.8
[controller]
kind = "{controller}"
[observer]
level = "{observer}"
{extra}''')
    return path


def test_the_command_line_runs_validates_and_compares_user_components(tmp_path):
    good = _file(tmp_path, "st", "super_twisting", "disturbance_observer", "[components.super_twisting]\nalpha = 40.0\n")
    r = _cli("run", str(good), "--out", str(tmp_path / "out"), "--no-figures")
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "out" / "st" / "metrics.json").read_text())
    assert m["completed"] and m["joints"][0]["tracking_rmse_post"] < 1e-3 and "detection" in m
    bad = _file(tmp_path, "bad", "super_twisting", "local", "[components.super_twisting]\nalpha = 1e9\n")
    r = _cli("validate", str(bad))
    lines = r.stderr.splitlines()
    assert r.returncode == 2 and lines[:3] == [f"plugin {PLUGINS[0]}: registered controller super_twisting",
                                               f"plugin {PLUGINS[1]}: registered observer disturbance_observer",
                                               f"plugin {PLUGINS[2]}: registered fault dead_zone"]
    assert lines[3:] == ["dftc: error: components.super_twisting.alpha: must be <= 1e+06, got 1e+09"]
    r = subprocess.run([sys.executable, "-m", "dftc", "validate", str(good)], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr == ("dftc: error: observer.level: must be one of 'local', 'torque_sensor', "
                                              "'model_based', 'momentum', 'truth', 'oracle', got 'disturbance_observer' "
                                              "(a component of a plugin? pass --plugin FILE)\n")
    r = subprocess.run([sys.executable, "-m", "dftc", "--plugin", str(tmp_path / "none.py"), "validate", str(good)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.startswith("dftc: error: --plugin: no such file")

    r = _cli("compare", str(_file(tmp_path, "cmp", "dftc", "local")), "--out", str(tmp_path / "cmp"))
    assert r.returncode == 0, r.stderr[-2000:]
    import csv
    rows = list(csv.DictReader((tmp_path / "cmp" / "comparison.csv").open()))
    variants = {(r["controller"], r["observer"]) for r in rows}
    assert ("super_twisting", "disturbance_observer") in variants and ("dftc", "disturbance_observer") in variants
    assert len(variants) == 6 * 6                       # 5 built-in controller variants + 1, 5 levels + 1
    mine = [r for r in rows if r["controller"] == "super_twisting" and r["observer"] == "local" and r["joint"] == "1"]
    assert len(mine) == 1 and mine[0]["decentralized"] == "true" and mine[0]["completed"] == "true"
    assert float(mine[0]["tracking_rmse_post"]) < 1e-3
    figure = json.loads((tmp_path / "cmp" / "comparison.json").read_text())["figure"]      # comparison.png's curves
    assert figure == {"observer": "torque_sensor", "curves": ["dftc (practical)", "dftc_nocomp (practical)", "pid",
                                                             "computed_torque", "smc", "super_twisting"]}


def test_the_schema_and_the_component_list_carry_the_user_components():
    r = _cli("schema")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    alpha = s["properties"]["components"]["properties"]["super_twisting"]["properties"]["alpha"]
    assert alpha == {"type": "number", "minimum": 0.0, "maximum": 1e6, "default": 30.0,
                     "description": "alpha [rad^(1/2)/s^(3/2)]: the square-root term, per unit of M_i"}
    assert "disturbance_observer" in s["properties"]["observer"]["properties"]["level"]["enum"]
    r = _cli("components")
    assert r.returncode == 0 and "controller super_twisting: super-twisting" in r.stdout
    assert "    width: width [N m] of the band of commands that deliver nothing (number in [0, 1e+12], required)" \
        in r.stdout


def test_a_campaign_runs_user_components_on_its_workers(plugins, tmp_path):
    from dftc.studies.campaign import spec
    from dftc.studies.campaign.execute import run_campaign
    c = spec.from_dict({"name": "user_components", "bases": ["paper_config_a"], "chunk_size": 2,
                        "set": {"simulation.duration": 1.5},
                        "axes": {"controller": ["super_twisting"], "observer": ["disturbance_observer", "local"],
                                 "fault_kind": ["bias"], "fault_magnitude": [10.0], "fault_joint": [1],
                                 "fault_onset": [0.5]},
                        "recovery": {"time": 0.5, "tolerance": 0.05}})
    res = run_campaign(c, tmp_path / "camp", "", workers=1, progress=False)
    import pyarrow.parquet as pq
    runs = pq.read_table(tmp_path / "camp" / "runs").to_pylist()
    assert res["runs"] == 2 and len(runs) == 2
    assert {r["observer"] for r in runs} == {"disturbance_observer", "local"}
    assert all(r["completed"] and r["recovered"] for r in runs)


def test_an_installed_package_registers_through_its_entry_point(tmp_path):
    pkg = tmp_path / "dftc_demo_fault"
    pkg.mkdir()
    (pkg / "__init__.py").write_text((ROOT / "examples" / "dead_zone.py").read_text())
    info = tmp_path / "dftc_demo_fault-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: dftc-demo-fault\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[dftc.components]\ndead_zone = dftc_demo_fault:COMPONENTS\n")
    env = {**__import__("os").environ, "PYTHONPATH": str(tmp_path)}
    r = subprocess.run([sys.executable, "-m", "dftc", "components"], capture_output=True, text=True, env=env)
    assert r.returncode == 0 and "fault dead_zone: no torque for |u| <= width" in r.stdout
    assert "(registered)" in r.stdout.split("fault dead_zone")[1].splitlines()[0]


def test_a_broken_plugin_is_one_line_and_exit_2(tmp_path):
    bad = tmp_path / "broken.py"
    bad.write_text("import dftc\nraise RuntimeError('no motor table')\n")
    dup = tmp_path / "dup.py"
    dup.write_text("import dftc\nfrom dftc.components import registry\n"
                   "COMPONENTS = [dftc.Component(name='pid', kind='controller', doc='x', "
                   "step=registry.get('controller', 'smc').step)]\n")
    for plugin, needle in ((bad, "RuntimeError: no motor table"), (dup, "controller 'pid' is a built-in controller's name"),
                           ("no_such_module_here", "cannot import no_such_module_here")):
        r = subprocess.run([sys.executable, "-m", "dftc", "--plugin", str(plugin), "components"], capture_output=True,
                           text=True)
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and needle in r.stderr, r.stderr
