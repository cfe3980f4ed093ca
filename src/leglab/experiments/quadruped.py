"""The bounding quadruped's part of the demo and the report (docs/quadruped.md): Scout II's
bound and its touchdown-angle map, and the seed's reduction tested on the Cheetah's pronk
along the pitch inertia."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

#: Scout II's bound (docs/quadruped.md) and the Cheetah pronk's one-leg runner
SCOUT_GUESS = {"apex_height": 0.366, "speed": 1.097, "pitch": 0.0, "pitch_rate": -3.65}


def run_quadruped(out: Path, *, demo: bool = True, echo=print):
    """Write ``out/quadruped/``: the bound's gait and angle map, the pronk's reduction.
    Returns the report's rows (a dict per result: ``map``, ``text``, ``seconds``)."""
    import matplotlib.pyplot as plt

    import leglab

    from ..io import save_result
    from ..quadruped.studies import pronk_reduction

    folder = Path(out) / "quadruped"
    folder.mkdir(parents=True, exist_ok=True)
    rows = []
    # Scout II's bound and the map of its touchdown angles
    t = time.perf_counter()
    scout = leglab.scout_quadruped()
    bound = leglab.find_gait(scout, **SCOUT_GUESS)
    mu = np.abs(bound.multipliers[~bound.trivial])
    text = (f"Scout II's bound: apex {bound.state['apex_height']:.4f} m, "
            f"{bound.state['speed']:.4f} m/s, pitch rate {math.degrees(bound.state['pitch_rate']):.1f}°/s; "
            f"{bound.contact_sequence}; |μ| {', '.join(f'{m:.3f}' for m in sorted(mu, reverse=True))} "
            f"({'stable' if bound.stable else 'unstable'})")
    echo("  " + text)
    rows.append({"map": "scout_bound", "text": text, "seconds": time.perf_counter() - t})
    t = time.perf_counter()
    n = 21 if demo else 101
    angles = np.radians(np.linspace(65.0, 80.0, n))
    x = bound.coordinates
    ds = leglab.stability_map(scout, {"front_angle": angles, "hind_angle": angles},
                              apex_height=x[0], speed=x[2], start={"pitch": x[1], "pitch_rate": x[3]},
                              max_steps=10, progress=False)
    save_result(ds, folder / "scout_angle_map.nc")
    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    mesh = ax.pcolormesh(np.degrees(angles), np.degrees(angles), ds.steps.values.T, shading="nearest",
                         cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="apexes before the fall (of 10)")
    ax.plot(math.degrees(scout.front_angle), math.degrees(scout.hind_angle), "r+", ms=12, label="the bound")
    ax.set_xlabel("front touchdown angle α_f [deg]")
    ax.set_ylabel("hind touchdown angle α_h [deg]")
    ax.set_title("Scout II from its bound's apex", fontsize="small")
    ax.legend(fontsize="x-small")
    fig.tight_layout()
    fig.savefig(folder / "scout_angle_map.png", dpi=110)
    plt.close(fig)
    text = (f"Scout II, {n} × {n} touchdown angles 65–80°: {int((ds.steps == 10).sum())} points run "
            "10 apexes from the bound's apex")
    echo("  " + text)
    rows.append({"map": "scout_angle_map", "text": text, "seconds": time.perf_counter() - t})
    # the seed's reduction on the Cheetah's pronk
    t = time.perf_counter()
    leg = leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1)
    runner = leglab.SpringMass(leg, 0.5, math.radians(65))
    gait = leglab.find_gait(runner, 0.147, float(runner.speed_at(0.147, runner.energy(0.16, 1.5))))
    inertias = np.round(np.linspace(0.6, 2.0, 15 if demo else 57), 4)
    red = pronk_reduction(leglab.cheetah_quadruped(leg=leg), gait, inertias)
    save_result(red, folder / "cheetah_pronk.nc")
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    ax.plot(red.dimensionless_inertia, red.pitch_multiplier, "o-", label="the pitch's multiplier")
    ax.axhline(red.attrs["runner_multiplier"], color="k", lw=1, label="the one-leg runner's")
    for level in (1.0, -1.0):
        ax.axhline(level, color="gray", ls=":", lw=1)
    ax.axvspan(red.attrs["stable_from"], red.attrs["stable_to"], color="tab:green", alpha=0.15,
               label="the pronk is stable")
    ax.set_ylim(-2.5, 3.0)
    ax.set_xlabel("dimensionless pitch inertia J = I/(m d_f d_h)")
    ax.set_ylabel("multiplier")
    ax.set_title("The Cheetah's pronk is the seed's one-leg runner, but for its pitch", fontsize="small")
    ax.legend(fontsize="x-small")
    fig.tight_layout()
    fig.savefig(folder / "cheetah_pronk.png", dpi=110)
    plt.close(fig)
    text = (f"The seed's reduction: the Cheetah's pronk is its one-leg runner (apex "
            f"{gait.apex_height:.4f} m, multiplier {red.attrs['runner_multiplier']:.3f}) at every J, "
            f"stable only for J in [{red.attrs['stable_from']:.3f}, {red.attrs['stable_to']:.3f}]")
    echo("  " + text)
    rows.append({"map": "cheetah_pronk", "text": text, "seconds": time.perf_counter() - t})
    return rows
