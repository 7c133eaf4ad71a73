"""Trace signals are real attributes (dir() and tab completion see them), with a short repr."""
from __future__ import annotations

import inspect

import numpy as np
import pytest

from dftc.io.trace import SIGNALS, Trace


def _trace(**kw) -> Trace:
    t = np.arange(5) * 0.01
    signals = {name: np.full((5, 2), float(k)) for k, name in enumerate(SIGNALS)}
    return Trace(scenario="demo", dt=1e-3, control_period=1e-2, record_period=1e-2, duration=0.05,
                 fault_joints=[1], fault_onsets=[0.02], t=t, signals=signals, **kw)


def test_every_signal_is_a_documented_property_that_dir_lists():
    tr = _trace()
    names = set(dir(tr))
    for k, name in enumerate(SIGNALS):
        assert name in names
        assert isinstance(inspect.getattr_static(Trace, name), property)
        assert getattr(tr, name) is tr.signals[name] and float(getattr(tr, name)[0, 0]) == k
    assert "[rad]" in Trace.q.__doc__ and "[N m]" in Trace.f_a_hat.__doc__


def test_a_signal_beyond_the_standard_ones_is_listed_and_a_missing_one_is_an_attribute_error():
    tr = _trace()
    tr.signals["extra"] = np.zeros((5, 2))
    assert "extra" in dir(tr) and tr.extra is tr.signals["extra"]
    del tr.signals["u"]
    with pytest.raises(AttributeError, match="'u'"):
        tr.u
    assert not hasattr(tr, "nothing")


def test_repr_names_the_run_in_one_short_line():
    tr = _trace()
    text = repr(tr)
    assert text == ("<Trace 'demo': 0.04 of 0.05 s, 2 joints, completed, 5 samples of " + ", ".join(SIGNALS) + ">")
    tr.completed = False
    assert "diverged" in repr(tr) and "\n" not in repr(tr)


def test_the_scenario_text_travels_in_trace_npz(tmp_path):
    tr = _trace(scenario_toml='name = "demo"\n')
    tr.save(tmp_path / "t.npz")
    back = Trace.load(tmp_path / "t.npz")
    assert back.scenario_toml == 'name = "demo"\n' and np.array_equal(back.q, tr.q)
    _trace().save(tmp_path / "u.npz")
    assert Trace.load(tmp_path / "u.npz").scenario_toml == ""
