"""Gait-branch figures: the bifurcation diagram, multipliers on the unit circle, and
stability-boundary curves over a map."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .maps import _DISPLAY

_MARKERS = {"fold": ("s", "fold (λ = +1)"), "period_doubling": ("o", "period doubling (λ = −1)"),
            "neimark_sacker": ("D", "Neimark–Sacker (|λ| = 1)")}
_COLOURS = {"fold": "tab:blue", "period_doubling": "tab:red", "neimark_sacker": "tab:green"}


def _points(branch):
    return getattr(branch, "points", branch)


def _display(name):
    return _DISPLAY.get(name, (name, 1.0))


def bifurcation_diagram(branch, ax=None, title=None):
    """Parameter against apex height: stable gaits solid, unstable dashed, both apexes of a
    period-2 gait, and the bifurcations marked and labelled.  ``branch`` is a
    :class:`~leglab.Branch` or its ``points`` Dataset (e.g. read back with
    :func:`leglab.load`).  Returns the axes."""
    ds = _points(branch)
    if ax is None:
        _, ax = plt.subplots(figsize=(5.5, 4))
    name = ds.attrs["parameter"]
    xlabel, scale = _display(name)
    x = ds[name].values * scale
    orbit = next((v for v in ds.data_vars if str(v).startswith("orbit_")), None)
    shown = orbit[len("orbit_"):] if orbit else "apex_height" if "apex_height" in ds else None
    if shown is None:
        raise ValueError("the branch has no apex height or orbit to draw (a model whose section "
                         "has more coordinates reports them in its 'state' variable)")
    heights = ds[orbit].values if orbit else ds[shown].values[:, None]
    stable = ds["stable"].values == 1
    segment = ds["segment"].values
    for seg in np.unique(segment):
        on = segment == seg
        colour = "k" if seg == 0 else "tab:purple"
        for k in range(heights.shape[1]):
            y = heights[on, k]
            if np.all(np.isnan(y)):
                continue
            xs, st = x[on], stable[on]
            for want, style in ((True, "-"), (False, "--")):
                # draw runs of equal stability, joined at the points where it changes
                mask = st == want
                if not mask.any():
                    continue
                grow = mask | np.r_[False, mask[:-1]] | np.r_[mask[1:], False]
                ax.plot(np.where(grow, xs, np.nan), np.where(grow, y, np.nan), style,
                        color=colour, lw=1.6 if want else 1.0,
                        label=(f"period {int(ds['period'].values[on][0])}, "
                               f"{'stable' if want else 'unstable'}") if k == 0 else None)
    labels = ds["label"].values
    for kind, (marker, text) in _MARKERS.items():
        at = labels == kind
        if at.any():
            ax.plot(x[at], ds[shown].values[at], marker, color=_COLOURS[kind], ms=7,
                    mfc="white", mew=1.5, label=text, zorder=5)
            for xi, yi in zip(x[at], ds[shown].values[at]):
                ax.annotate(f"{xi:.3f}", (xi, yi), textcoords="offset points", xytext=(6, 6),
                            fontsize="x-small", color=_COLOURS[kind])
    ax.set_xlabel(xlabel)
    unit = ds[shown].attrs.get("units", "")
    ax.set_ylabel("apex height y* [m]" if shown == "apex_height" else
                  f"{ds[shown].attrs.get('long_name', shown)}{f' [{unit}]' if unit else ''}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="x-small", loc="best")
    if title:
        ax.set_title(title, fontsize="small")
    return ax


def multipliers(branch, ax=None, title=None, vmin=None, vmax=None, colorbar=True):
    """The non-trivial Floquet multipliers of every branch point in the complex plane,
    coloured by the parameter (from ``vmin`` to ``vmax``, in the axis' display units),
    with the unit circle.  Returns the axes."""
    ds = _points(branch)
    if ax is None:
        _, ax = plt.subplots(figsize=(4.5, 4))
    name = ds.attrs["parameter"]
    label, scale = _display(name)
    mu = ds["multiplier_real"].values + 1j * ds["multiplier_imag"].values
    keep = ds["trivial"].values == 0
    p = np.repeat(ds[name].values[:, None] * scale, mu.shape[1], axis=1)
    theta = np.linspace(0, 2 * np.pi, 361)
    ax.plot(np.cos(theta), np.sin(theta), color="0.5", lw=1)
    sc = ax.scatter(mu.real[keep], mu.imag[keep], c=p[keep], s=10, cmap="viridis", vmin=vmin,
                    vmax=vmax)
    if colorbar:
        ax.figure.colorbar(sc, ax=ax, label=label)
    ax.set_aspect("equal")
    lim = max(1.5, min(4.0, float(np.nanmax(np.abs(mu[keep]))) * 1.05 if keep.any() else 1.5))
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_xlabel("Re λ")
    ax.set_ylabel("Im λ")
    ax.grid(True, alpha=0.3)
    if title:
        ax.set_title(title, fontsize="small")
    return ax


def boundary_overlay(boundary, ax):
    """Draw the curves of :func:`leglab.stability_boundary` over a map's axes (as drawn by
    :func:`steps_map` or :func:`stable_region`, with the same parameters on x and y)."""
    ds = boundary
    xname, yname = ds.attrs["x"], ds.attrs["y"]
    _, sx = _display(xname)
    _, sy = _display(yname)
    drawn = set()
    for c in range(ds.sizes["curve"]):
        kind = str(ds["kind"].values[c])
        x = ds[xname].values[c] * sx
        y = ds[yname].values[c] * sy
        ax.plot(x, y, "-", color=_COLOURS.get(kind, "k"), lw=2,
                label=None if kind in drawn else _MARKERS.get(kind, (None, kind))[1])
        drawn.add(kind)
    ax.legend(fontsize="x-small", loc="best")
    return ax
