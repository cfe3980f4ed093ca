"""Basin and rough-ground figures."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import BoundaryNorm, ListedColormap

_COLOURS = ["0.75", "black", "tab:orange", "khaki"]  # fell, period 1, period 2, unsettled


def basin_map(ds, ax=None, title=None):
    """A basin (:func:`leglab.basin`) in the seed's grayscale: starts that settle on a
    period-1 gait in black, on a period-2 gait in orange, still running in khaki, falls in
    grey (lighter: sooner); the gaits reached marked (for a conservative runner, the
    settled apexes, which trace its gait family).  Speed on x, apex height on y."""
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 4))
    if len(ds["outcome"].dims) == 1:
        return _basin_line(ds, ax, title)
    out = ds["outcome"].transpose("apex_height", "speed").values.astype(float)
    steps = ds["steps"].transpose("apex_height", "speed").values.astype(float)
    cap = int(ds.attrs["option_max_steps"])
    x, y = ds["speed"].values, ds["apex_height"].values
    fell = np.where(out == 0, steps, np.nan)
    ax.pcolormesh(x, y, fell, cmap="Greys", vmin=-cap / 3, vmax=cap * 1.5, shading="nearest")
    shown = np.where(out >= 1, out, np.nan)
    ax.pcolormesh(x, y, shown, cmap=ListedColormap(_COLOURS[1:]),
                  norm=BoundaryNorm([0.5, 1.5, 2.5, 3.5], 3), shading="nearest")
    if ds.sizes.get("gait", 0):
        ax.plot(ds["gait_speed"], ds["gait_apex_height"], "o", mfc="white", mec="tab:red",
                mew=2, ms=8, label="gait")
    else:
        settled = ds["outcome"].values == 1
        ax.plot(ds["final_speed"].values[settled], ds["final_apex_height"].values[settled], ".",
                color="tab:red", ms=2, label="settled apexes (the gaits)")
    from matplotlib.patches import Patch

    handles = [Patch(color=c, label=t) for c, t in zip(
        _COLOURS, ["fell", "period-1 gait", "period-2 gait", "not settled"])]
    ax.legend(handles=handles + ax.get_legend_handles_labels()[0], fontsize="x-small", loc="best")
    ax.set_xlabel("vx0 [m/s]")
    ax.set_ylabel("y0 [m]")
    ax.set_xlim(x.min(), x.max())
    ax.set_ylim(y.min(), y.max())
    if title:
        ax.set_title(title, fontsize="small")
    return ax


def _basin_line(ds, ax, title):
    """A basin along one axis: steps to settle (black) or steps before the fall (grey)."""
    from .maps import _grid, _title

    (name,) = ds["outcome"].dims
    x, xl = _grid(ds, name)
    out = ds["outcome"].values
    settled = (out == 1) | (out == 2)
    ax.bar(x, np.where(out == 0, ds["steps"].values, 0), width=np.gradient(x), color="0.75",
           label="fell after (steps)")
    ax.bar(x, np.where(settled, ds["settle_steps"].values, 0), width=np.gradient(x),
           color="black", label="settled on a gait after (steps)")
    ax.set_xlabel(xl)
    ax.set_ylabel("steps")
    ax.legend(fontsize="x-small")
    _title(ds, ax, title)
    return ax


#: the most bars of a first-passage histogram
MAX_BARS = 200


def first_passage(runs, ax=None, title=None):
    """Histogram of the steps before the fall of :func:`leglab.rough_ground`'s runs, with
    the mean first-passage time and its interval.  Returns the axes."""
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 3.5))
    steps = runs["steps"].values
    cap = int(runs.attrs["max_steps"])
    # at most MAX_BARS bars, each a whole number of steps wide, drawn as one artist: a bar per
    # step count of a 40,000-step cap took longer to draw than the runs took
    width = max(1, math.ceil((cap + 1) / MAX_BARS))
    counts, edges = np.histogram(steps, bins=np.arange(0, cap + width + 1, width) - 0.5)
    ax.stairs(counts, edges, fill=True, color="0.3")
    a = runs.attrs
    ax.set_xlabel("steps before the fall")
    ax.set_ylabel("runs")
    ax.set_title(title or f"σ = {1e3 * a['sigma']:.3g} mm: MFPT {a['mfpt']:.3g} "
                 f"[{a['mfpt_low']:.3g}, {a['mfpt_high']:.3g}] steps", fontsize="small")
    return ax


def mfpt_map(ds, ax=None, title=None):
    """Mean first-passage time over a sweep (``stability_map(method="rough_ground")``), in
    grayscale on a log scale up to ``max_steps`` (black: no fall in ``max_steps`` or more);
    a 1-D sweep gives the MFPT with its confidence band.  Returns the axes."""
    from matplotlib.colors import LogNorm

    from .maps import _axes_of, _grid, _title

    if ax is None:
        _, ax = plt.subplots(figsize=(5, 4))
    cap = float(ds.attrs["option_max_steps"])
    if len(ds.dims) == 1:
        (name,) = ds.dims
        x, xl = _grid(ds, name)
        m = np.minimum(ds["mfpt"].values, 10 * cap)
        ax.fill_between(x, np.minimum(ds["mfpt_low"].values, 10 * cap),
                        np.minimum(ds["mfpt_high"].values, 10 * cap), color="0.8", label="95 % interval")
        ax.plot(x, m, "k-", label="MFPT")
        ax.set_yscale("log")
        ax.set_xlabel(xl)
        ax.set_ylabel("MFPT [steps]")
        ax.legend(fontsize="x-small")
        _title(ds, ax, title)
        return ax
    xname, yname = _axes_of(ds)
    x, xl = _grid(ds, xname)
    y, yl = _grid(ds, yname)
    m = np.clip(ds["mfpt"].transpose(yname, xname).values, 0.1, cap)
    mesh = ax.pcolormesh(x, y, m, cmap="gray_r", norm=LogNorm(0.1, cap), shading="nearest")
    ax.figure.colorbar(mesh, ax=ax, label="MFPT [steps]")
    ax.set_xlabel(xl)
    ax.set_ylabel(yl)
    _title(ds, ax, title)
    return ax
