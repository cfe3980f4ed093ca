"""The bounding quadruped's figures: a stride drawn (the body and both legs), its pitch over
time and its footfalls."""

from __future__ import annotations

import math

import numpy as np

from ..animation import FRONT_COLOUR, HIND_COLOUR, quadruped_pose


def quadruped_stride(trajectory, *, poses: int = 9, title: str | None = None):
    """A stride of the quadruped in three panels: the body and both legs at ``poses``
    instants, evenly in time, over the ground (the motion's x to scale); the pitch over time;
    the footfalls (each leg's stance as a bar, the gait's contact sequence).

    Returns the figure.

    Examples
    --------
    >>> import leglab
    >>> traj = leglab.simulate(leglab.scout_quadruped(), 0.366, 1.097, pitch=0.0, pitch_rate=-3.649)
    >>> fig = leglab.plot.quadruped_stride(traj)
    """
    import matplotlib.pyplot as plt

    from .._validate import check_integer

    check_integer("poses", poses, 1)
    tr = trajectory
    if tr.time.size < 2:
        raise ValueError("the trajectory has fewer than two samples: nothing to draw")
    q = tr.model
    fig, (top, mid, bottom) = plt.subplots(3, 1, figsize=(7.5, 6.6), height_ratios=[2.2, 1.2, 0.6])
    ks = np.unique(np.searchsorted(tr.time, np.linspace(tr.time[0], tr.time[-1], poses)).clip(0, tr.time.size - 1))
    for j, k in enumerate(ks):
        quadruped_pose(top, tr, k, alpha=0.25 + 0.75 * (j + 1) / len(ks), spring=False)
    top.plot(tr.x, tr.z, ":", color="0.4", lw=1, label="the COM's path")
    L = max(q.front_touchdown_length, q.hind_touchdown_length)
    left = min(tr.x.min() - q.hind_distance - L, np.nanmin(tr.hind_foot) if np.isfinite(tr.hind_foot).any() else np.inf)
    right = max(tr.x.max() + q.front_distance + L, np.nanmax(tr.front_foot) if np.isfinite(tr.front_foot).any() else -np.inf)
    top.axhline(0.0, color="0.3", lw=1)
    top.fill_between([left, right], 0.0, -0.08 * L, color="0.85", zorder=0)
    top.set_xlim(left, right)
    top.set_aspect("equal")
    top.set_xlabel("x [m]")
    top.set_ylabel("z [m]")
    top.legend(fontsize="x-small", loc="upper right")
    top.set_title(title or f"{tr.sections} section(s) of the quadruped "
                  f"(J = {q.dimensionless_inertia:.3g}); pitch amplitude "
                  f"{math.degrees(tr.pitch_amplitude):.3g}°", fontsize="small")
    mid.plot(tr.time, np.degrees(tr.pitch), color="k")
    mid.set_ylabel("pitch θ [deg]")
    mid.axhline(0.0, color="0.6", lw=0.8)
    mid.set_xlim(tr.time[0], tr.time[-1])
    mid.tick_params(labelbottom=False)
    for row, (end, colour) in enumerate((("front", FRONT_COLOUR), ("hind", HIND_COLOUR))):
        standing = np.isfinite(getattr(tr, f"{end}_foot"))
        edges = np.flatnonzero(np.diff(np.r_[0, standing.astype(int), 0]))
        bars = [(tr.time[a], tr.time[min(b, tr.time.size - 1)] - tr.time[a]) for a, b in zip(edges[::2], edges[1::2])]
        bottom.broken_barh(bars, (row + 0.15, 0.7), color=colour)
    bottom.set_yticks([0.5, 1.5], ["front", "hind"])
    bottom.set_ylim(0, 2)
    bottom.set_xlim(tr.time[0], tr.time[-1])
    bottom.set_xlabel("time [s]")
    fig.tight_layout()
    return fig
