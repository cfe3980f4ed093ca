"""The gait entries of experiment files: ``[[branches]]`` (a gait continued both ways
along a parameter, with its bifurcations) and ``[[boundaries]]`` (the fold and
period-doubling curves of a parameter plane, drawn over one of the experiment's maps).

::

    [[branches]]
    name = "alpha"
    parameter = "angle_of_attack_deg"     # degrees at this edge
    range = [60.0, 80.0]                  # continued from the model's value to both ends
    fixed = { speed = 5.0, apex_height = 1.0 }   # the start: its energy, or a gait guess
    vary = { preload = [0.0, 0.02] }      # optional: one branch per value

    [[boundaries]]
    name = "alpha_k"
    fixed = { speed = 5.0, apex_height = 1.0 }
    sweep = { angle_of_attack_deg = [50.0, 80.0], stiffness = [5000.0, 50000.0] }
    over = "alpha_k"                      # the map to draw the curves over
"""

from __future__ import annotations

import itertools
import math
import time
from pathlib import Path

import numpy as np

_BRANCH_KEYS = {"name", "parameter", "range", "fixed", "vary", "max_points"}
_BOUNDARY_KEYS = {"name", "sweep", "fixed", "over"}


def check_entries(exp):
    """Validate the gait entries of an experiment before any work."""
    from ..parameters import PARAMETERS
    from . import check_number, to_si

    for kind, entries, keys in (("branches", exp.branches, _BRANCH_KEYS),
                                ("boundaries", exp.boundaries, _BOUNDARY_KEYS)):
        for entry in entries:
            where = f"{exp.name}.{kind}.{entry.get('name', '?')}"
            unknown = set(entry) - keys
            if unknown:
                raise ValueError(f"{where}: unknown keys {sorted(unknown)}; valid: {sorted(keys)}")
            if kind == "branches":
                rng = entry.get("range")
                if not (isinstance(rng, list) and len(rng) == 2):
                    raise ValueError(f"{where}: range must be [low, high]; got {rng!r}")
                for i, value in enumerate(rng):
                    check_number(value, f"{where}.range[{i}]")
                name = str(entry.get("parameter", ""))
                si = to_si({name: np.asarray(rng, dtype=float)}, where)
                if next(iter(si)) not in PARAMETERS:
                    raise ValueError(f"{where}: unknown parameter {name!r}")
            else:
                sweep = entry.get("sweep", {})
                if len(sweep) != 2 or not all(isinstance(v, list) and len(v) == 2
                                              for v in sweep.values()):
                    raise ValueError(f"{where}: sweep must hold two ranges [low, high]; got {sweep!r}")
                for axis, values in sweep.items():
                    for i, value in enumerate(values):
                        check_number(value, f"{where}.sweep.{axis}[{i}]")
                to_si({k: np.asarray(v, dtype=float) for k, v in sweep.items()}, where)


def _start(model, start):
    """The start gait of an entry: at the start state's energy (conservative runner: the
    stable gait there, else any) or from the start state as a guess."""
    from ..stability import find_gait, fixed_points

    y0 = start.get("apex_height", model.leg.rest_length)
    if model.conservative:
        energy = start.get("energy")
        if energy is None:
            energy = float(model.energy(y0, start["speed"]))
        fp = fixed_points(model, energy)
        pick = (fp.stable or tuple(fp))[:1]
        return find_gait(model, pick[0].apex_height, pick[0].speed) if pick else None
    gait = find_gait(model, y0, start["speed"])
    return gait if gait.converged else None


def _label(value, name):
    if name == "angle_of_attack":
        return f"{math.degrees(value):.3f}°"
    return f"{value:.4g}"


def run_branches(exp, out: Path, echo) -> list[dict]:
    import matplotlib.pyplot as plt

    from ..io import save
    from ..plot import bifurcation_diagram, multipliers
    from ..stability import continue_gait
    from ..parameters import current_value
    from . import MapSpec, _split_fixed, to_si

    summaries = []
    for entry in exp.branches:
        vary = entry.get("vary", {}) or {}
        combos = []
        for values in itertools.product(*vary.values()):
            combo = {}
            for key, value in zip(vary, values):  # "a,b" varies two parameters together
                names = key.split(",")
                combo |= dict(zip(names, value if len(names) > 1 else [value]))
            combos.append(combo)
        parameter, (lo, hi) = next(iter(to_si({entry["parameter"]: np.asarray(entry["range"], float)},
                                              exp.name).items()))
        for combo in combos:
            fixed = dict(entry.get("fixed", {})) | {k: float(v) for k, v in combo.items()}
            name = "_".join([entry["name"]] + [f"{k.removesuffix('_deg')}{v:g}"
                                               for k, v in combo.items()])
            model, start = _split_fixed(exp, MapSpec(name, "branch", {}, to_si(fixed, exp.name)))
            t0 = time.perf_counter()
            gait = _start(model, start)
            if gait is None:
                text = f"{name}: no gait of the runner at its start state to continue"
                echo(text)
                summaries.append({"map": name, "text": text, "seconds": 0.0})
                continue
            here = float(current_value(model, parameter))
            branches = [continue_gait(gait, model, parameter, stop,
                                      max_points=int(entry.get("max_points", 200)))
                        for stop in (lo, hi) if stop != here]
            seconds = time.perf_counter() - t0
            fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
            from ..plot.maps import _DISPLAY

            scale = _DISPLAY.get(parameter, ("", 1.0))[1]
            span = [scale * lo, scale * hi]
            for k, (side, br) in enumerate(zip(("low", "high"), branches)):
                br.points.attrs.update(experiment=exp.name, figure=exp.figure)
                save(br.points, out / f"{name}_{side}.nc")
                bifurcation_diagram(br, ax=ax1)
                multipliers(br, ax=ax2, vmin=min(span), vmax=max(span), colorbar=k == 0)
            ax1.set_title(f"{exp.figure}\n{name}", fontsize="small")
            handles = dict(zip(*ax1.get_legend_handles_labels()[::-1]))
            ax1.legend(handles.values(), handles.keys(), fontsize="x-small")
            fig.tight_layout()
            fig.savefig(out / f"{name}.png", dpi=110)
            plt.close(fig)
            bifs = [b for br in branches for b in br.bifurcations]
            found = ", ".join(f"{b.kind.replace('_', ' ')} at {_label(b.value, parameter)}"
                              for b in sorted(bifs, key=lambda b: b.value)) or "no bifurcation"
            ends = "; ".join(br.points.attrs["ends"] for br in branches)
            text = (f"{name}: gait y* = {gait.apex_height:.4f} m, {found} ({ends}); "
                    f"{sum(len(br) for br in branches)} points, {seconds:.2f} s")
            echo(text)
            summaries.append({"map": name, "text": text, "seconds": seconds,
                              "bifurcations": [(b.kind, b.value) for b in bifs],
                              "gait_apex_height": gait.apex_height, "gait_speed": gait.speed})
    return summaries


def run_boundaries(exp, out: Path, maps: dict, echo) -> list[dict]:
    import matplotlib.pyplot as plt

    from ..io import save
    from ..plot import boundary_overlay, stable_region, steps_map
    from ..stability import stability_boundary
    from . import MapSpec, _split_fixed, to_si

    summaries = []
    for entry in exp.boundaries:
        name = entry["name"]
        sweep = to_si({k: np.asarray(v, float) for k, v in entry["sweep"].items()}, exp.name)
        model, start = _split_fixed(exp, MapSpec(name, "boundary", sweep,
                                                 to_si(dict(entry.get("fixed", {})), exp.name)))
        # the runner's own values must lie in the box (else it starts from the middle)
        from ..parameters import current_value

        for key, (lo, hi) in sweep.items():
            if not lo <= float(current_value(model, key)) <= hi:
                model = _with(model, key, 0.5 * (lo + hi))
        t0 = time.perf_counter()
        ds = stability_boundary(model, {k: tuple(v) for k, v in sweep.items()}, **start)
        seconds = time.perf_counter() - t0
        ds.attrs.update(experiment=exp.name, figure=exp.figure)
        save(ds, out / f"{name}_boundary.nc")
        over = maps.get(entry.get("over"))
        fig, ax = plt.subplots(figsize=(5, 4))
        if over is not None:
            (steps_map if "steps" in over[0] else stable_region)(over[0], ax=ax,
                                                                 title=f"{exp.figure}\n{name}")
        boundary_overlay(ds, ax)
        fig.tight_layout()
        fig.savefig(out / f"{name}_boundary.png", dpi=110)
        plt.close(fig)
        kinds = ", ".join(str(k).replace("_", " ") for k in ds.kind.values) or "no curve"
        versus = (f"; the {'×'.join(str(n) for n in over[0].sizes.values())} grid map took {over[1]:.2f} s, "
                  f"{over[1] / seconds:.1f}× the curves' time" if over is not None else "")
        text = f"{name} boundary: {kinds} curves in {seconds:.2f} s{versus}"
        echo(text)
        summaries.append({"map": f"{name}_boundary", "text": text, "seconds": seconds})
    return summaries


def _with(model, name, value):
    from ..stability.continuation import with_parameter

    return with_parameter(model, name, value)
