"""The figure of dftc compare (figures/comparison_plot.py): a record of one sample per bin draws lines
without bands, and torques of very different sizes share a symmetric log axis."""
from __future__ import annotations

import numpy as np
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure

from dftc.figures.comparison_plot import MAX_POINTS, plot_comparison, reduce_curve


def _curves(n):
    t = np.arange(n) * 1e-3
    quiet = reduce_curve(t, 1e-3 * np.sin(t), 5.0 * np.cos(t), True)
    loud = reduce_curve(t, 1e-1 * np.sin(9 * t), 4000.0 * np.sin(50 * t), True)
    return [("dftc", {1: quiet}), ("pid", {1: loud})]


def _spy(monkeypatch):
    seen = {}

    def spy(fig, path, *args, **kwargs):
        seen["bands"] = sum(isinstance(c, PolyCollection) for ax in fig.axes for c in ax.collections)
        seen["scales"] = [ax.get_yscale() for ax in fig.axes]
        seen["titles"] = [ax.get_title() for ax in fig.axes]
        seen["header"] = fig.get_suptitle()
    monkeypatch.setattr(Figure, "savefig", spy)
    return seen


def test_one_sample_per_bin_draws_no_band_and_loud_torques_go_symlog(tmp_path, monkeypatch):
    seen = _spy(monkeypatch)
    plot_comparison(_curves(MAX_POINTS), "arm", {1: 1.0}, "local", tmp_path / "c.png")   # 1.5 s at 1 kHz
    assert seen["bands"] == 0 and seen["header"].endswith("\nlines: every sample")
    assert seen["scales"] == ["symlog", "symlog"]
    assert seen["titles"][1] == "joint 1: control torque (symlog, linear within \u00b11e+00 N m)"
    plot_comparison(_curves(4 * MAX_POINTS), "arm", {1: 1.0}, "local", tmp_path / "c.png")
    assert seen["bands"] == 4 and seen["header"].endswith("\nlines: 4 ms bin means; shaded: min\u2013max per bin")
