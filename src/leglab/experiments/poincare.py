"""The seed's Poincaré-map figures as built-in experiments (seed Figs. 2.6-2.8).

Each ``[[poincare_figures]]`` entry is a runner (``model``, a ``[model]`` table: angles as
``*_deg``) started at ``start = [y0, vx0]``: its apex return map at that start's energy, with
the diagonal and the fixed points (Figs. 2.6 and 2.7), and its apex heights step by step from
the start until it falls or reaches ``max_steps`` (Fig. 2.8).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

_KEYS = {"name", "kind", "figure", "model", "start", "max_steps", "samples"}
_KINDS = ("poincare",)


def _entry(entry, where):
    from .config import build_model, check_number

    start = entry.get("start")
    if not (isinstance(start, list) and len(start) == 2):
        raise ValueError(f"{where}: start must be [y0, vx0] (m, m/s); got {start!r}")
    for k, value in enumerate(start):
        check_number(value, f"{where}.start[{k}]")
    for key in ("max_steps", "samples"):
        if key in entry:
            check_number(entry[key], f"{where}.{key}", integer=True)
    return build_model(dict(entry.get("model", {})), f"{where}.model"), (float(start[0]), float(start[1]))


def check_poincare_entries(exp):
    """Validate an experiment's Poincaré figures before any work."""
    from .config import figure_entries

    for entry, where in figure_entries(exp, "poincare_figures", _KEYS, _KINDS):
        _entry(entry, where)


def apex_sequence(runner, apex_height, speed, max_steps):
    """The apex heights from a start, step by step, until the runner falls or ``max_steps``:
    (heights, speeds, the steps run, the status of the fall or OK)."""
    from ..engine.status import StepStatus

    heights, speeds = [apex_height], [speed]
    state = np.array([[apex_height, speed]])
    status = StepStatus.OK
    for _ in range(max_steps):
        run = runner.section_map(state, steps=1)
        if run.steps[0] < 1:
            status = StepStatus(int(run.status[0]))
            break
        state = run.states
        heights.append(float(state[0, 0]))
        speeds.append(float(state[0, 1]))
    return np.array(heights), np.array(speeds), len(heights) - 1, status


def run_poincare_figures(exp, out: Path, echo, demo: bool = False) -> list[dict]:
    """Make the experiment's Poincaré figures in ``out``: PNG and NetCDF each."""
    import matplotlib.pyplot as plt
    import xarray as xr

    from ..io import save_result
    from ..plot import poincare
    from ..stability import fixed_points
    from .config import figure_entries

    summaries = []
    for entry, where in figure_entries(exp, "poincare_figures", _KEYS, _KINDS):
        t0 = time.perf_counter()
        runner, (y0, vx0) = _entry(entry, where)
        energy = float(runner.energy(y0, vx0))
        fp = fixed_points(runner, energy, samples=int(entry.get("samples", 400)))
        cap = int(entry.get("max_steps", 100))
        heights, speeds, steps, status = apex_sequence(runner, y0, float(runner.speed_at(y0, energy)), cap)
        fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4.5))
        poincare(fp, ax=left)
        left.set_title(f"{entry.get('figure', '')}: the apex return map at E = {energy:.5g} J", fontsize="small")
        right.plot(np.arange(heights.size), heights, "o-", ms=3, color="k")
        right.set_xlabel("step")
        right.set_ylabel("apex height [m]")
        right.set_title(f"from y0 = {y0:g} m, vx0 = {vx0:g} m/s: "
                        + (f"falls after {steps} steps ({status.name})" if status.name != "OK"
                           else f"runs {steps} steps"), fontsize="small")
        fig.tight_layout()
        fig.savefig(out / f"{entry['name']}.png", dpi=110)
        plt.close(fig)
        s = fp.samples
        save_result(xr.Dataset(
            {"next_apex_height": ("apex_height", np.asarray(s.next_apex_height), {"units": "m"}),
             "sequence_apex_height": ("step", heights, {"units": "m"}),
             "sequence_speed": ("step", speeds, {"units": "m/s"})},
            coords={"apex_height": ("apex_height", np.asarray(s.apex_height), {"units": "m"}),
                    "step": ("step", np.arange(heights.size))},
            attrs={"energy": energy, "fixed_points": len(fp.points), "steps": steps, "status": status.name,
                   "model": repr(runner), "figure": entry.get("figure", "")}), out / f"{entry['name']}.nc")
        points = ", ".join(f"{p.apex_height:.4f} m (λ {p.multiplier:+.3f})" for p in fp.points) or "none"
        text = (f"{entry['name']}: E = {energy:.5g} J; fixed points: {points}; from y0 = {y0:g} m, vx0 = {vx0:g} m/s "
                + (f"it falls after {steps} steps ({status.name})" if status.name != "OK" else f"it runs {steps} steps"))
        echo("  " + text)
        summaries.append({"map": entry["name"], "seconds": time.perf_counter() - t0, "text": text,
                          "fixed_points": len(fp.points), "stable_fixed_points": sum(p.stable for p in fp.points),
                          "steps": steps, "energy": energy})
    return summaries
