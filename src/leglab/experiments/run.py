"""Running an experiment: every map, its NetCDF and its figure, and the summaries printed."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from .config import Experiment, _split_fixed, reference_model


def summarize(ds) -> dict:
    """Headline numbers of a map: stable fraction, stable ranges, minimal stable speed
    (a basin: the starts that settle on a gait; rough ground: MFPT over max_steps)."""
    if "mfpt" in ds:
        mask = ds["mfpt"] >= ds.attrs["option_max_steps"]
    elif "outcome" in ds:
        mask = (ds["outcome"] == 1) | (ds["outcome"] == 2)
    else:
        mask = (ds["stable"] == 1) if "stable" in ds else (ds["steps"] >= ds.attrs["option_max_steps"])
    out = {"points": int(mask.size), "stable_points": int(mask.sum()),
           "stable_fraction": float(mask.mean())}
    for dim in ds.dims:
        along = mask.any([d for d in ds.dims if d != dim]) if len(ds.dims) > 1 else mask
        values = ds[dim].values[along.values]
        scale = 180 / math.pi if dim == "angle_of_attack" else 1.0
        unit = "deg" if dim == "angle_of_attack" else ds[dim].attrs.get("units", "")
        if values.size:
            out[f"{dim}_range"] = (float(values.min() * scale), float(values.max() * scale), unit)
    if "speed" in ds.dims and out["stable_points"] and "outcome" not in ds:
        out["min_stable_speed"] = out["speed_range"][0]
    if "mfpt" in ds:
        out["median_mfpt"] = float(np.median(ds["mfpt"].values))
    if "settle_steps" in ds and out["stable_points"]:
        out["mean_settle_steps"] = float(ds["settle_steps"].values[mask.values].mean())
    return out


def run_experiment(exp: Experiment, out: Path, *, scale: float = 1.0, demo: bool = False,
                   progress: bool | None = None, echo=print, client=None) -> list[dict]:
    """Run every map of an experiment; write NetCDF and PNG per map into ``out``.

    ``client``: a Dask client whose cluster runs the maps (see
    :func:`leglab.stability_map`).  Returns one summary dict per map.  Stopped by Ctrl-C, a
    map writes what it computed (``<name>.partial.nc``, beside a complete result of an
    earlier run, never over it), and the experiment ends there.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..io import is_partial, save_result
    from ..plot import basin_map, mfpt_map, stable_region, steps_map
    from ..sweep import stability_map

    out = Path(out) / exp.name
    out.mkdir(parents=True, exist_ok=True)
    summaries = []
    maps = {}
    for spec in exp.expand(demo=demo, scale=scale):
        model, start = _split_fixed(exp, spec)
        t0 = time.perf_counter()
        ds = stability_map(model, spec.sweep, method=spec.method, progress=progress, client=client,
                           **start, **spec.options)
        ds.attrs["experiment"] = exp.name
        ds.attrs["figure"] = exp.figure
        reference = None
        if spec.reference_leg == "telescopic":
            sweep = {("stiffness" if k == "k10" else k): v for k, v in spec.sweep.items()}
            reference = stability_map(reference_model(model), sweep, method=spec.method,
                                      progress=progress, client=client, **start)
            save_result(reference, out / f"{spec.name}_slip.nc")
        written = save_result(ds, out / f"{spec.name}.nc")
        if is_partial(ds) or (reference is not None and is_partial(reference)):
            # Ctrl-C: what was computed is written (beside a complete result, never over it),
            # and the experiment stops here
            summaries.append({"map": spec.name, "text": f"{spec.name}: interrupted after "
                              f"{int(ds.attrs.get('points_done', 0)):,} of {ds.attrs.get('points')} "
                              f"points; wrote {written}", "interrupted": True})
            echo(summaries[-1]["text"])
            return summaries
        if len(ds.dims) <= 2:
            fig, ax = plt.subplots(figsize=(5, 4))
            if spec.method == "steps_to_fall":
                steps_map(ds, ax=ax, title=f"{exp.figure}\n{spec.name}")
            elif spec.method == "basin":
                basin_map(ds, ax=ax, title=f"{exp.figure}\n{spec.name}")
            elif spec.method == "rough_ground":
                mfpt_map(ds, ax=ax, title=f"{exp.figure}\n{spec.name}")
            else:
                stable_region(ds, reference=reference, ax=ax, title=f"{exp.figure}\n{spec.name}")
            fig.tight_layout()
            fig.savefig(out / f"{spec.name}.png", dpi=110)
            plt.close(fig)
        summary = {"map": spec.name, "seconds": time.perf_counter() - t0, **summarize(ds)}
        maps[spec.name] = (ds, summary["seconds"])
        summaries.append(summary)
        echo(_format_summary(summary))
    from .gaits import run_boundaries, run_branches
    from .hopper import run_hopper_figures
    from .poincare import run_poincare_figures
    from .quadruped import run_quadruped_figures

    summaries += run_branches(exp, out, echo)
    summaries += run_boundaries(exp, out, maps, echo)
    summaries += run_hopper_figures(exp, out, echo, demo=demo)
    summaries += run_quadruped_figures(exp, out, echo, demo=demo)
    summaries += run_poincare_figures(exp, out, echo, demo=demo)
    return summaries


def _format_summary(s: dict) -> str:
    if "text" in s:
        return s["text"]
    bits = [f"{s['map']}: {s['stable_points']}/{s['points']} stable ({100 * s['stable_fraction']:.1f} %)"]
    for key, value in s.items():
        if key.endswith("_range"):
            bits.append(f"{key[:-6]} {value[0]:.4g}–{value[1]:.4g} {value[2]}")
    if "min_stable_speed" in s:
        bits.append(f"min stable speed {s['min_stable_speed']:.3g} m/s")
    if "median_mfpt" in s:
        bits.append(f"median MFPT {s['median_mfpt']:.3g} steps")
    if "mean_settle_steps" in s:
        bits.append(f"settled after {s['mean_settle_steps']:.2g} steps on average")
    bits.append(f"{s['seconds']:.1f} s")
    return ", ".join(bits)
