"""Heatmaps of a campaign's recovery rate over fault magnitude x joint, drawn from summary.json alone.

One figure per base x observer level (x each value of any other varied axis but the seed): one
column of panels per controller, one row per fault kind that has a magnitude (its magnitudes from
mildest to most severe, left to right), and one more row for the kinds without one (x: the kinds;
the fault-free kind spans every joint; more than MAX_COLUMNS magnitudes are pooled into bins).
Colour (cividis, colour-blind safe): the share of runs recovered, 0 to 100 %, written in each cell
above its number of runs (n =); a black box marks the envelope of each joint (summary.envelope); grey: not run.
"""
from __future__ import annotations

import re
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from dftc.io.atomic import replacing  # noqa: F401
from dftc.figures.plots import DPI, WIDTH_IN  # noqa: F401
from dftc.studies.campaign.summary import STANDARD, axis_order

INSIDE = ("seed", "fault_magnitude", "fault_joint", "fault_kind", "controller")   # drawn within one figure
UNITS = {"value": "N m", "amplitude": "N m", "limit": "N m", "k": ""}
CMAP = "cividis"          # colour-blind safe and perceptually uniform, dark blue (0 %) to yellow (100 %)
MAX_WIDTH_IN = 30.0
CELL_IN = 0.42            # width of one magnitude cell
JOINT_IN = 0.4            # height of one joint row (the rate and, below it, the runs)
MAX_COLUMNS = 12          # magnitudes of one kind drawn one by one; more are pooled into BINS bins
BINS = 10


def _safe(text) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "-", str(text)).strip("-") or "none"


def _sorted(values):
    return sorted(set(values), key=axis_order)


def _extras(summary: dict) -> list[str]:
    """The varied axes, beyond base and observer, that select a figure."""
    return [a for a in summary["axes"] if a not in STANDARD and a not in INSIDE]


def figure_plan(summary: dict) -> list[tuple[str, dict]]:
    """(file name, selection {axis: value}) of each figure, in order: recovery_<base>_<observer>.png,
    with _<axis>-<value> for each further varied axis (none where the runs leave it null: a component's
    field in the runs of another); names made file-safe and unique."""
    axes = ["base", "observer", *_extras(summary)]
    keys = _sorted(tuple(c["key"].get(a) for a in axes) for c in summary["cells"])
    out, used = [], set()
    for k in keys:
        stem = "_".join(["recovery", _safe(k[0]), _safe(k[1]), *(f"{_safe(a)}-{_safe(v)}" for a, v in
                                                                  zip(axes[2:], k[2:]) if v is not None)])
        name, n = f"{stem}.png", 1
        while name in used:
            n += 1
            name = f"{stem}-{n}.png"
        used.add(name)
        out.append((name, dict(zip(axes, k))))
    return out


def _select(summary: dict, table: str, base, observer, where: dict) -> list[dict]:
    sel = {"base": base, **({"observer": observer} if observer is not None else {}), **where}
    return [c for c in summary[table] if all(c["key"].get(a) == v for a, v in sel.items())]


def _text_colour(rgba) -> str:
    r, g, b = rgba[:3]
    return "white" if 0.299 * r + 0.587 * g + 0.114 * b < 0.45 else "black"


def _label(kind: str, parameter: str | None) -> str:
    if not parameter:
        return kind
    unit = UNITS.get(parameter, "")
    return f"{parameter} [{unit}]" if unit else parameter


def _columns(mags: list, severity: int) -> tuple[list[tuple[str, tuple]], bool]:
    """The x columns of one kind, mildest first: (tick, magnitudes pooled in it), and whether they are
    bins. Beyond MAX_COLUMNS magnitudes (a random campaign draws a new one per run) they are pooled
    into BINS bins, geometric where the magnitudes are positive and span more than a decade."""
    mags = sorted(mags, key=lambda m: severity * m)
    if len(mags) <= MAX_COLUMNS:
        return [(f"{m:g}", (m,)) for m in mags], False
    lo, hi = min(mags), max(mags)
    edges = np.geomspace(lo, hi, BINS + 1) if lo > 0 and hi > 10 * lo else np.linspace(lo, hi, BINS + 1)
    index = np.clip(np.searchsorted(edges, mags, side="right") - 1, 0, BINS - 1)
    bins = [tuple(m for m, i in zip(mags, index) if i == b) for b in range(BINS)]
    bins = [b for b in bins if b]
    return [(f"{min(b):.3g}–{max(b):.3g}", b) for b in sorted(bins, key=lambda b: severity * b[0])], True


def plot_recovery(summary: dict, path, base, observer=None, where: dict | None = None) -> Path:
    """Draw the recovery heatmaps of ``base`` (and ``observer``, and the axis values ``where``) from
    ``summary`` (summary.summarize) to ``path``, atomically. A selection that still holds several
    values of an axis outside the panels is refused (ValueError naming the axis)."""
    where = dict(where or {})
    cells = _select(summary, "cells", base, observer, where)
    if not cells:
        raise ValueError(f"base: no cells for {base!r} (observer {observer!r}, {where})")
    for a in summary["axes"]:
        if a not in INSIDE and len({c["key"].get(a) for c in cells}) > 1:
            raise ValueError(f"{a}: several values in the selection; name one")
    observer = cells[0]["key"].get("observer")
    meta = summary.get("meta", {})
    severity = meta.get("severity", {})
    parameter = meta.get("magnitude_parameter", {})
    level = summary.get("envelope_level", 0.95)
    by = {tuple(c["key"].get(a) for a in ("controller", "fault_kind", "fault_magnitude", "fault_joint")): c
          for c in cells}
    controllers = _sorted(c["key"]["controller"] for c in cells)
    kinds = _sorted(c["key"]["fault_kind"] for c in cells)
    graded = [k for k in kinds if any(c["key"]["fault_kind"] == k and c["key"]["fault_magnitude"] is not None
                                      for c in cells)]
    plain = [k for k in kinds if k not in graded]
    joints = [j for j in _sorted(c["key"]["fault_joint"] for c in cells) if j is not None] or [None]
    # per row: (kind or None for the kinds without a magnitude, its columns, binned)
    rows = [(k, *_columns(_sorted(c["key"]["fault_magnitude"] for c in cells if c["key"]["fault_kind"] == k),
                          severity.get(k, 1))) for k in graded]
    if plain:
        rows.append((None, [(k, (k,)) for k in plain], False))
    boxes = {}
    for e in _select(summary, "envelope", base, observer, where):
        if e["envelope"] is not None:
            boxes[(e["key"]["controller"], e["key"]["fault_kind"], e["key"]["fault_joint"])] = e["envelope"]
    nx = max(len(cols) for _, cols, _ in rows)
    width = min(MAX_WIDTH_IN, max(WIDTH_IN, len(controllers) * (CELL_IN * nx + 0.9) + 1.6))
    height = len(rows) * (JOINT_IN * len(joints) + 1.25) + 1.1
    cmap = plt.get_cmap(CMAP).with_extremes(bad="0.88")
    fig, axes = plt.subplots(len(rows), len(controllers), figsize=(width, height), dpi=DPI, squeeze=False,
                             layout="constrained")
    size = 7 if width / max(1, len(controllers) * nx) >= 0.3 else 6
    image = None

    def pooled(ctl, kind, members, joint):
        """(recovery rate, runs) of the cells (ctl, kind, member, joint) together; (None, 0) without runs."""
        found = [by.get((ctl, kind, m, joint) if kind is not None else (ctl, m, None, joint)) for m in members]
        k = sum(c["recovery"]["successes"] for c in found if c is not None)
        n = sum(c["recovery"]["n"] for c in found if c is not None)
        return (k / n if n else None), n

    try:
        for i, (kind, cols, binned) in enumerate(rows):
            for j, ctl in enumerate(controllers):
                ax = axes[i, j]
                grid = np.full((len(joints), len(cols)), np.nan)
                runs = np.zeros((len(joints), len(cols)), dtype=int)
                spans = []
                for x, (_, members) in enumerate(cols):
                    for y, joint in enumerate(joints):
                        v, runs[y, x] = pooled(ctl, kind, members, joint)
                        grid[y, x] = np.nan if v is None else v
                    v, n = pooled(ctl, kind, members, None) if kind is None else (None, 0)
                    if v is not None and np.all(np.isnan(grid[:, x])):      # a kind without a joint (none)
                        grid[:, x], runs[:, x] = v, n
                        spans.append(x)
                image = ax.imshow(grid, cmap=cmap, vmin=0.0, vmax=1.0, aspect="auto", interpolation="nearest")
                for x in range(len(cols)):
                    for y in ([(len(joints) - 1) / 2.0] if x in spans else range(len(joints))):
                        v = grid[int(y), x]
                        if np.isfinite(v):
                            ink = _text_colour(cmap(v))
                            ax.text(x, y - 0.12, f"{100.0 * v:.0f}", ha="center", va="center", fontsize=size,
                                    color=ink)
                            ax.text(x, y + 0.24, f"n={runs[int(y), x]}", ha="center", va="center",
                                    fontsize=size - 1, color=ink)
                for y, joint in enumerate(joints):
                    m = boxes.get((ctl, kind, joint)) if kind is not None else None
                    at = [x for x, (_, members) in enumerate(cols) if m in members]
                    if at:
                        ax.add_patch(Rectangle((at[0] - 0.5, y - 0.5), 1.0, 1.0, fill=False,
                                               edgecolor="black", linewidth=1.8, zorder=3))
                ticks = [t for t, _ in cols]
                cell_in = (width - 1.6) / len(controllers) / len(cols)
                turn = max(map(len, ticks)) * 0.075 > 0.95 * cell_in
                ax.set_xticks(range(len(cols)), ticks, rotation=30 if turn else 0, fontsize=8,
                              ha="right" if turn else "center")
                ax.vlines(np.arange(1, len(cols)) - 0.5, -0.5, len(joints) - 0.5, color="white", linewidth=0.8)
                for x in range(len(cols)):
                    if x not in spans:
                        ax.hlines(np.arange(1, len(joints)) - 0.5, x - 0.5, x + 0.5, color="white", linewidth=0.8)
                ax.set_yticks(range(len(joints)), ["—" if jn is None else str(jn) for jn in joints], fontsize=8)
                if i == 0:
                    ax.set_title(ctl, fontsize=10)
                if j == 0:
                    ax.set_ylabel(f"{kind if kind is not None else 'no magnitude'}\njoint", fontsize=9)
                xlabel = _label(kind, parameter.get(kind)) if kind is not None else "fault kind"
                ax.set_xlabel(xlabel + (", binned" if binned else ""), fontsize=8)
        bar = fig.colorbar(image, ax=axes, shrink=min(1.0, 4.0 / height + 0.3), pad=0.01)
        bar.set_ticks([0.0, 0.25, 0.5, 0.75, 1.0], labels=["0", "25", "50", "75", "100"])
        bar.set_label("runs recovered [%]")
        what = ", ".join([f"observer {observer}", *(f"{a} = {v}" for a, v in where.items() if v is not None)])
        legend = (f"box: the envelope (most severe magnitude recovered in ≥ {100 * level:g} % of its runs, with every "
                  "milder one); in a cell: % recovered, n = its runs; grey: not run")
        fig.suptitle("\n".join([f"Recovery over fault magnitude × joint: {base}, {what}",
                                *textwrap.wrap(legend, int(width * 72 / (10 * 0.55)))]), fontsize=10)
        path = Path(path)
        with replacing(path) as tmp:
            fig.savefig(tmp, dpi=DPI)
    finally:
        plt.close(fig)
    return path


def figures(summary: dict, out_dir) -> list[Path]:
    """Every figure of ``figure_plan`` drawn into ``out_dir`` (made if missing); their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, sel in figure_plan(summary):
        where = {a: v for a, v in sel.items() if a not in ("base", "observer")}
        paths.append(plot_recovery(summary, out / name, sel["base"], sel["observer"], where))
    return paths


__all__ = ["plot_recovery", "figures", "figure_plan", "UNITS"]
