"""Controlled-hopper figures (seed Figs. 3.3, 3.4 and 3.7)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np


def _phase(result, phase, step):
    tr = result.trajectory
    return tr.where((tr.phase == phase) & (tr.step == step), drop=True)


def swing_commands(result, step=1, fig=None):
    """Seed Fig. 3.3: commanded leg length and motor angle, and the leg's angle, over one flight."""
    fig = fig or plt.figure(figsize=(8, 3.5))
    ax1, ax2 = fig.subplots(1, 2)
    f = _phase(result, 0, step)
    t = f.time - f.time[0]
    ax1.plot(t, 1e3 * f.leg_length, color="k")
    ax1.set_xlabel("t [s]")
    ax1.set_ylabel("L_flight [mm]")
    ax2.plot(t, np.degrees(f.motor_angle), label="motor (virtual leg)")
    ax2.plot(t, np.degrees(f.leg_angle), label="leg")
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("angle [deg]")
    ax2.legend(fontsize="small")
    fig.tight_layout()
    return fig


def hopper_overview(result, fig=None):
    """Seed Fig. 3.4: COM path with apexes marked; apex energy, speed and height over the steps."""
    fig = fig or plt.figure(figsize=(9, 7))
    axes = fig.subplots(4, 1)
    tr, s = result.trajectory, result.steps
    axes[0].plot(tr.x, tr.y, color="0.4", lw=1)
    axes[0].plot(s.apex_x, s.apex_height, "o", ms=3, color="k")
    axes[0].set_xlabel("x [m]")
    axes[0].set_ylabel("y [m]")
    for ax, name, label in zip(axes[1:], ("energy", "speed", "apex_height"),
                               ("E [J]", "vx [m/s]", "y_apex [m]")):
        ax.plot(s.apex_x, s[name], marker=".", color="k")
        ax.set_ylabel(label)
        ax.set_xlabel("x [m]")
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


def hopper_stance_forces(result, step=1, ax=None):
    """Seed Fig. 3.7: leg force and the rotational spring and damper forces (M/L) during a stance."""
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3.5))
    st = _phase(result, 1, step)
    t = st.time - st.time[0]
    ax.plot(t, st.leg_force, label="leg spring")
    ax.plot(t, st.spring_force, label="rotational spring")
    ax.plot(t, st.damper_force, label="rotational damper")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("F [N]")
    ax.legend(fontsize="small")
    ax.grid(True, alpha=0.3)
    return ax.figure


def design_front(ds, ax=None, title=None):
    """:func:`leglab.design.design_search`'s designs: the largest step down against
    the slowest start speed, coloured by the seed's claims met, the trade-off front joined,
    the best design ringed and the seed's claim (3 cm, 0.7 m/s) starred.  Returns the axes."""
    if ax is None:
        _, ax = plt.subplots(figsize=(5.5, 4))
    speed = ds.minimal_speed.values
    step = -100 * ds.step_down.values
    ok = np.isfinite(speed) & np.isfinite(step)
    points = ax.scatter(speed[ok], step[ok], c=ds.claims_met.values[ok], cmap="viridis", vmin=0,
                        vmax=6, s=18, zorder=2)
    ax.figure.colorbar(points, ax=ax, label="seed claims met (of 6)")
    front = np.flatnonzero(ds.pareto.values == 1)
    front = front[np.argsort(speed[front])]
    ax.plot(speed[front], step[front], "k-", lw=1, label="trade-off front", zorder=1)
    best = int(ds.attrs["best"])
    ax.plot(speed[best], step[best], "o", ms=11, mfc="none", mec="r", label="best", zorder=3)
    ax.plot(0.7, 3.0, "*", ms=13, color="orange", mec="k", label="seed claim", zorder=3)
    ax.set_xlabel("slowest start speed [m/s]")
    ax.set_ylabel("largest step down [cm]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="best")
    ax.set_title(title if title is not None else f"{ds.sizes['design']} designs", fontsize="small")
    return ax
