"""A user component's mistakes end in one line that names the user's file and line.

Each plugin below is a small file written into a temporary folder and loaded by the command line
in a process of its own (``--plugin bad.py``, run from that folder). The line a message must
name is the one the plugin marks with ``#<``. A declaration refused when it is registered exits
with code 2 before anything compiles; a step that numba cannot type exits with code 3 after its
step alone is typed (about a second), before the loop is compiled; under ``--debug`` the loop
runs as plain Python, so a step's Python error names its own line.
"""
import os
import subprocess
import sys
from pathlib import Path

import pytest

import dftc
from dftc.components import checks, registry
from dftc.components.declare import DeclarationError

SIGNALS = "q, dq, qd, dqd, ddqd, tau_s, given, u_last, fa_last, fa_hat, f_nom"
HEAD = "import numpy as np\nfrom numba import njit\nimport dftc\n\n\n"


def _controller(body="    return s.qd - s.q\n", args="p, x, w, s, m, b, Ts", decl="", tail="COMPONENTS = [C]\n"):
    return (HEAD + f"@njit(inline='always')\ndef step({args}):\n{body}\n\n"
            f"C = dftc.Component(name='mine', kind='controller', step=step, doc='x'{decl})\n{tail}")


def _observer(update_args):
    return (HEAD + "@njit\ndef step(p, x, w, s, m, b, Ts):\n    return 0.0\n\n\n"
            f"@njit\ndef update({update_args}):  #<\n    x[0] = u\n\n\n"
            "COMPONENTS = [dftc.Component(name='obs', kind='observer', step=step, update=update, states=('z',), "
            "doc='x')]\n")


def _mark(source: str, needle: str = "dftc.Component(") -> str:
    """``source`` with the line that holds ``needle`` marked as the one a message must name."""
    lines = source.splitlines()
    at = next(i for i, ln in enumerate(lines) if needle in ln)
    lines[at] += "  #<"
    return "\n".join(lines) + "\n"


FAULT = (HEAD + "@njit\ndef step(p, x, k, prog, t, s, tau):  #<\n    return tau\n\n\n"
         "COMPONENTS = [dftc.Component(name='flt', kind='fault', step=step, doc='x')]\n")

# (plugin source or None for a module name, the words the one line must hold)
REFUSED = {
    "wrong arity": (_controller(args="p, x, s, m, b, Ts").replace("def step(p, x, s, m, b, Ts):",
                                                               "def step(p, x, s, m, b, Ts):  #<"),
                    "step(p, x, s, m, b, Ts) takes 6 parameters; a controller's step is step(p, x, w, s, m, b, Ts), "
                    "7 parameters"),
    "extra parameter": (_controller(args="p, x, w, s, m, b, Ts, extra").replace("extra):", "extra):  #<"),
                        "takes 8 parameters; a controller's step is step(p, x, w, s, m, b, Ts)"),
    "star args": (_controller(args="*args").replace("(*args):", "(*args):  #<"),
                  "step takes *args, **kwargs or keyword-only parameters"),
    "swapped parameters": (_controller(args="p, x, w, m, s, b, Ts").replace("b, Ts):", "b, Ts):  #<"),
                           "step's parameter 4 is named m, but the loop hands m as parameter 5"),
    "misspelt signal": (_controller("    e = s.qd - s.q\n    return e + s.ddq_d  #<\n"),
                        f"s.ddq_d: JointSignals has no field 'ddq_d' (did you mean ddqd or dqd?); its fields: {SIGNALS}"),
    "misspelt base": (_controller("    return b.sig_ff[0]  #<\n"),
                      "b.sig_ff: Bases has no field 'sig_ff' (did you mean sig_f or sig_g or sig_po?); its fields: sig_f, sig_g, sig_po, cpo, bpo, sig_pc, cpc, bpc"),
    "signal written": (_controller("    s.q = 1.0  #<\n    return 0.0\n"),
                       "sets s.q; the JointSignals it is handed are read only"),
    "missing return": (_controller("    e = s.qd - s.q\n").replace("def step(", "def step(  #<\n        "),
                       "step returns nothing; a controller's step returns the torque command u [N m]"),
    "observer update arity": (_observer("p, x, w, s, m, b, Ts"),
                              "update(p, x, w, s, m, b, Ts) takes 7 parameters; an observer's update is "
                              "update(p, x, w, s, m, b, u, Ts)"),
    "fault arity": (FAULT, "a fault's step is step(p, x, k, prog, t, s, q, dq, tau), 9 parameters"),
    "misspelt kind": (_mark(_controller().replace("kind='controller'", "kind='controler'")),
                      "component 'mine': kind 'controler' is not one of observer, controller, fault (did you mean "
                      "controller?)"),
    "not a component": ("COMPONENTS = [42]\n", "--plugin bad.py: COMPONENTS[0] is int 42, not a dftc.Component"),
    "COMPONENT without COMPONENTS": (HEAD + "COMPONENT = dftc.Component(name='mine', kind='controller', step=None)\n",
                                     "--plugin bad.py: registers no component (it defines COMPONENT but no "
                                     "COMPONENTS: add COMPONENTS = [COMPONENT])"),
    "step None": (_controller(tail="C2 = dftc.Component(name='two', kind='controller', step=None)  #<\n"
                                   "COMPONENTS = [C, C2]\n"),
                  "controller 'two': step must be a numba @njit function"),
    "empty list": (HEAD + "COMPONENTS = []\n", "--plugin bad.py: registers no component (COMPONENTS is empty)"),
    "COMPONENTS not a list": (_controller(tail="COMPONENTS = C\n"),
                              "--plugin bad.py: COMPONENTS is a list of dftc.Component, got Component"),
    "a module that registers nothing": (None, "--plugin os: registers no component (it has no COMPONENTS list"),
    "duplicate name": (_controller(tail="C2 = dftc.Component(name='mine', kind='controller', step=step)  #<\n"
                                        "COMPONENTS = [C, C2]\n"),
                       "controller 'mine' is registered already (declared at bad.py:"),
    "built-in name": (_mark(_controller().replace("name='mine'", "name='pid'")),
                      "controller 'pid' is a built-in controller's name; pick another (built-in controllers: dftc, pid"),
    "name with spaces": (_mark(_controller().replace("name='mine'", "name='my ctrl'")),
                         "controller 'my ctrl': a name is lower-case letters, digits and '_', at most 40"),
    "Param range": (_mark(_controller(decl=", params=(dftc.Param('gain', 0.5, 'g', lo=1.0, hi=0.0),)")),
                    "parameter gain: lo 1.0 is above hi 0.0"),
    "default outside range": (_mark(_controller(decl=", params=(dftc.Param('gain', 5.0, 'g', lo=0.0, hi=1.0),)")),
                              "parameter gain: the default 5.0 is outside its own range"),
    "states not names": (_mark(_controller(decl=", states=-1")),
                         "controller 'mine': states is a tuple of names, got -1"),
    "columns not names": (_mark(_controller(decl=", columns=3")),
                          "controller 'mine': columns is a tuple of names, got 3"),
    "name not a string": (_mark(_controller().replace("name='mine'", "name=['mine']")),
                          "controller ['mine']: a name is lower-case letters, digits and '_'"),
    "non-callable step": (HEAD + "COMPONENTS = [dftc.Component(name='mine', kind='controller', step=42)]  #<\n",
                          "controller 'mine': step must be a numba @njit function"),
    "plain Python step": (_mark(_controller().replace("@njit(inline='always')\n", "")),
                          "step must be a numba @njit function (it runs inside the compiled loop)"),
    "controller with an update": (_mark(_controller(decl=", update=step")), "only an observer has an update"),
    "controller with a fault's field": (_mark(_controller(decl=", acts_on='command'")),
                                        "controller 'mine': acts_on is a fault's field"),
    "controller with an observer's field": (_mark(_controller(decl=", needs_torque_sensor=True")),
                                            "needs_torque_sensor is an observer's field"),
    "beside an unknown observer": (_mark(_observer("p, x, w, s, m, b, u, Ts").replace("#<", "")
                                         .replace("update=update,", "beside=('dsmo',),")),
                                   "observer 'obs': runs beside 'dsmo', which is not a registered observer "
                                   "(registered: local, torque_sensor"),
    "Param without doc": (_mark(_controller(decl=", params=(dftc.Param('gain', 1.0),)")),
                          "TypeError: Param.__init__() missing 1 required positional argument: 'doc'"),
    "syntax error": ("import dftc\n\ndef step(p, x:  #<\n    return 0\n", "SyntaxError: "),
    "plugin raises": (HEAD + "value = 1\nCOMPONENTS = [undefined_name]  #<\n",
                      "NameError: name 'undefined_name' is not defined"),
    "plugin file missing": ("", "--plugin: no such file missing.py"),
}


def _dftc(*args, cwd, env=None):
    return subprocess.run([sys.executable, "-m", "dftc", *args], capture_output=True, text=True, timeout=300,
                          cwd=cwd, env=env)


def _marked(source: str) -> int | None:
    lines = [i + 1 for i, ln in enumerate(source.splitlines()) if "#<" in ln]
    return lines[0] if lines else None


@pytest.mark.parametrize("case", sorted(REFUSED))
def test_a_bad_component_is_refused_in_one_line_naming_its_file_and_line(case, tmp_path):
    source, words = REFUSED[case]
    ref = "os" if source is None else "missing.py" if source == "" else "bad.py"
    if source:
        (tmp_path / "bad.py").write_text(source)
    r = _dftc("--plugin", ref, "components", cwd=tmp_path)
    assert r.returncode == 2 and r.stdout == "", r.stderr
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("dftc: error: "), r.stderr
    assert words in r.stderr, r.stderr
    line = _marked(source or "")
    if line is not None:            # a declaration's or a step's line; the plugin's line where importing it failed
        at = "--plugin bad.py" if r.stderr.startswith("dftc: error: --plugin") else "bad.py"
        assert r.stderr.startswith(f"dftc: error: {at}:{line}: "), r.stderr


def test_the_builtins_and_the_examples_pass_the_checks_they_are_registered_with():
    root = Path(__file__).resolve().parents[1]
    with registry.isolated():
        got = [registry.load_plugin(str(root / "examples" / f))
               for f in ("super_twisting.py", "disturbance_observer.py", "dead_zone.py")]
        assert [[(c.kind, c.name) for c in g] for g in got] == [
            [("controller", "super_twisting")], [("observer", "disturbance_observer")], [("fault", "dead_zone")]]
        assert len([c for c in registry.components() if c.builtin]) == 18


def test_register_from_python_refuses_the_same_mistake_at_its_line():
    from numba import njit

    @njit
    def step(p, x, w, s, m, b, Ts):
        return s.fa_hatt
    line = step.py_func.__code__.co_firstlineno + 2
    with registry.isolated():
        with pytest.raises(DeclarationError) as e:
            dftc.register(dftc.Component(name="py_mine", kind="controller", step=step, doc="x"))
        assert "py_mine" not in registry.names("controller")
    assert str(e.value).startswith(f"{checks.shown(__file__)}:{line}: controller 'py_mine': s.fa_hatt: "
                                   "JointSignals has no field 'fa_hatt' (did you mean fa_hat or fa_last?)"), str(e.value)


def test_a_plugin_refused_half_way_leaves_nothing_registered(tmp_path):
    (tmp_path / "half.py").write_text(_controller(tail="COMPONENTS = [C, 42]\n"))
    with registry.isolated():
        before = registry.names("controller")
        with pytest.raises(DeclarationError, match=r"COMPONENTS\[1\] is int 42"):
            registry.load_plugin(str(tmp_path / "half.py"))
        assert registry.names("controller") == before and str(tmp_path / "half.py") not in registry.plugins()


def test_a_loaded_plugin_says_what_it_registered(tmp_path):
    root = Path(__file__).resolve().parents[1] / "examples"
    r = _dftc("--plugin", str(root / "super_twisting.py"), "--plugin", str(root / "dead_zone.py"), "components",
              cwd=tmp_path)
    assert r.returncode == 0 and "controller super_twisting" in r.stdout
    assert r.stderr == (f"plugin {root / 'super_twisting.py'}: registered controller super_twisting\n"
                        f"plugin {root / 'dead_zone.py'}: registered fault dead_zone\n")


# ----------------------------------------------------------------------------- what only numba sees

_SCENARIO = ('name = "short"\nrobot = {{model = "config_a"}}\ntrajectory = [{{sin = [[1.0, 1.0]]}}, '
             '{{sin = [[0.5, 2.0]]}}]\nsimulation = {{duration = 0.01}}\ncontroller = {{kind = "{kind}"}}\n')

UNCOMPILABLE = {
    "str and float": ("    u = s.q\n    if s.q > 0.0:\n        u = 'oops'\n    return u  #<\n",
                      "step failed to compile: Cannot unify float64 and Literal[str](oops)"),
    "field read in a callee": ("    return reads(s)\n", "JointSignals has no field 'qq'; its fields: " + SIGNALS),
    "returns a tuple": ("    return s.q, s.dq\n", "step returns UniTuple(float64 x 2), not a number"),
}
_CALLEE = "@njit\ndef reads(sig):\n    return sig.qq  #<\n\n\n"


@pytest.mark.parametrize("case", sorted(UNCOMPILABLE))
def test_a_step_numba_cannot_type_fails_in_one_line_at_its_line_with_exit_3(case, tmp_path):
    body, words = UNCOMPILABLE[case]
    source = _controller(body).replace(HEAD, HEAD + _CALLEE if "reads(" in body else HEAD)
    if "#<" not in source:
        source = source.replace("def step(", "def step(  #<\n        ")
    (tmp_path / "bad.py").write_text(source)
    (tmp_path / "s.toml").write_text(_SCENARIO.format(kind="mine"))
    r = _dftc("--plugin", "bad.py", "run", "s.toml", "--out", "out", "--no-figures", cwd=tmp_path)
    lines = r.stderr.splitlines()
    assert r.returncode == 3 and lines[0] == "plugin bad.py: registered controller mine", r.stderr
    assert len(lines) == 2 and words in lines[1], r.stderr
    assert lines[1].startswith(f"dftc: error: bad.py:{_marked(source)}: controller 'mine': "), r.stderr


def test_a_fault_step_numba_cannot_type_is_refused_though_no_scenario_names_it(tmp_path):
    source = FAULT.replace("#<", "").replace("s, tau)", "s, q, dq, tau)").replace("    return tau\n",
                                                                             "    return tau + 'N m'  #<\n")
    (tmp_path / "bad.py").write_text(source)
    (tmp_path / "s.toml").write_text(_SCENARIO.format(kind="pid"))
    r = _dftc("--plugin", "bad.py", "run", "s.toml", "--out", "out", "--no-figures", cwd=tmp_path)
    lines = r.stderr.splitlines()
    assert r.returncode == 3 and lines[0] == "plugin bad.py: registered fault flt", r.stderr
    assert len(lines) == 2 and lines[1] == (f"dftc: error: bad.py:{_marked(source)}: fault 'flt': step failed to "
                                            "compile: no implementation of add(float64, Literal[str](N m))"), r.stderr


@pytest.mark.parametrize("command", ["validate", "campaign", "tune"])
def test_validate_campaign_and_tune_find_a_step_that_does_not_compile_before_any_worker(command, tmp_path):
    """The driver types each user step alone first: one line and exit 3, no worker's traceback."""
    body, words = UNCOMPILABLE["str and float"]
    source = _controller(body)
    (tmp_path / "bad.py").write_text(source)
    (tmp_path / "s.toml").write_text(_SCENARIO.format(kind="mine"))
    (tmp_path / "c.toml").write_text('name = "c"\nbases = ["paper_config_a"]\n[set]\n"simulation.duration" = 8.0\n'
                                     '[axes]\ncontroller = ["mine", "dftc"]\n')
    (tmp_path / "t.toml").write_text('name = "t"\nbases = ["paper_config_a"]\n[set]\n"simulation.duration" = 8.0\n'
                                     '[axes]\ncontroller = ["mine"]\nseed = { from = 1, to = 1 }\n'
                                     '[held_out]\nseed = { from = 21, to = 21 }\n[tune]\ntrials = 2\ngeneration = 2\n'
                                     '[tune.params]\n"controller.k2" = { low = 1.0, high = 10.0 }\n')
    args = {"validate": ["validate", "s.toml"], "campaign": ["campaign", "c.toml", "--out", "out", "--workers", "1"],
            "tune": ["tune", "t.toml", "--out", "out", "--workers", "1"]}[command]
    r = _dftc("--plugin", "bad.py", *args, cwd=tmp_path)
    lines = r.stderr.splitlines()
    assert r.returncode == 3 and lines[0] == "plugin bad.py: registered controller mine", r.stderr
    assert len(lines) == 2 and words in lines[1] and "Traceback" not in r.stderr, r.stderr
    assert lines[1].startswith(f"dftc: error: bad.py:{_marked(source)}: controller 'mine': "), r.stderr
    assert not (tmp_path / "out" / "runs").exists()            # nothing was run


def test_verbose_adds_numba_s_traceback_above_the_line(tmp_path):
    body, words = UNCOMPILABLE["str and float"]
    (tmp_path / "bad.py").write_text(_controller(body))
    (tmp_path / "s.toml").write_text(_SCENARIO.format(kind="mine"))
    r = _dftc("--plugin", "bad.py", "--verbose", "run", "s.toml", "--out", "out", cwd=tmp_path)
    lines = r.stderr.splitlines()
    assert r.returncode == 3 and "Traceback (most recent call last):" in lines
    assert any("numba.core.errors.TypingError" in ln for ln in lines) and words in lines[-1], r.stderr


_OUT_OF_BOUNDS = "    e = s.qd - s.q\n    return e * x[3]  #<\n"


@pytest.mark.parametrize("how", ["--debug", "DFTC_DEBUG=1"])
def test_debug_runs_the_step_as_python_so_its_error_names_its_line(how, tmp_path):
    """x has no state (x[3] is out of bounds): compiled code does not check, plain Python raises."""
    source = _controller(_OUT_OF_BOUNDS)
    (tmp_path / "bad.py").write_text(source)
    (tmp_path / "s.toml").write_text(_SCENARIO.format(kind="mine"))
    env = dict(os.environ, DFTC_DEBUG="1") if how.startswith("DFTC") else None
    flag = ["--debug"] if how == "--debug" else []
    r = _dftc(*flag, "--plugin", "bad.py", "run", "s.toml", "--out", "out", "--no-figures", cwd=tmp_path, env=env)
    lines = r.stderr.splitlines()
    assert r.returncode == 3 and lines[0] == "plugin bad.py: registered controller mine", r.stderr
    assert len(lines) == 2 and lines[1] == (
        f"dftc: error: bad.py:{_marked(source)}: in step, run uncompiled (--debug): IndexError: index 3 is out of "
        "bounds for axis 0 with size 0"), r.stderr


def test_debug_from_python_runs_the_command_again_uncompiled_and_leaves_the_environment(tmp_path, capfd):
    from dftc import cli
    source = _controller(_OUT_OF_BOUNDS)
    (tmp_path / "bad.py").write_text(source)
    (tmp_path / "s.toml").write_text(_SCENARIO.format(kind="mine"))
    before = dict(os.environ)
    code = cli.main(["--debug", "--plugin", str(tmp_path / "bad.py"), "run", str(tmp_path / "s.toml"), "--out",
                     str(tmp_path / "out"), "--no-figures"])
    err = capfd.readouterr().err.splitlines()
    assert code == 3 and dict(os.environ) == before and "mine" not in registry.names("controller")
    assert err == [f"plugin {tmp_path / 'bad.py'}: registered controller mine",
                   f"dftc: error: {tmp_path / 'bad.py'}:{_marked(source)}: in step, run uncompiled (--debug): "
                   "IndexError: index 3 is out of bounds for axis 0 with size 0"]


def test_a_step_that_reads_the_p_networks_centres_passes_the_probe():
    """The probe types Bases as the loop builds it (the centres cpo, cpc are (K, inputs)): a valid step
    that evaluates the controller's p network, as the paper's controller does, compiles alone."""
    import numpy as np
    from numba import njit
    from dftc.components.rbf import rbf_eval
    from dftc.engine.probe import allocates

    @njit(inline="always")
    def step(p, x, w, s, m, b, Ts):
        rbf_eval(b.cpc, b.bpc, abs(s.q), 0.0, b.sig_pc)
        rbf_eval(b.cpo, b.bpo, abs(s.dq), 0.0, b.sig_po)
        return b.sig_pc[0] + b.sig_po[0] + b.cpc[0, 0]
    with registry.isolated():
        c = dftc.register(dftc.Component(name="uses_p", kind="controller", step=step, doc="x"))
        assert allocates(c if c is not None else registry.get("controller", "uses_p")) is False
