"""The controlled hopper's figures as built-in experiments (seed chapter 3, Figs. 3.4-3.7).

An experiment's ``[hopper]`` table picks the hopper (``configuration = "closest"`` or
``"seed"``, Table 3.3 unchanged) and each ``[[hopper_figures]]`` entry regenerates one figure
under each of its ``readings`` (``[stance_motor, damper]`` pairs; ``demo_readings`` for the
coarse run): ``kind = "step_study"`` (Figs. 3.4 and 3.5: the path, apex energy, speed and
height over the seed's ±1.5 cm steps), ``"stance_forces"`` (Fig. 3.7: the leg force against
the hip's spring and damper forces in the last stance of a steady run of ``steps`` steps) or
``"sensing"`` (Fig. 3.6: the leg-force error from a potentiometer error on β, and the
apex-speed error the hopper tolerates).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

_KINDS = ("step_study", "stance_forces", "sensing")
_KEYS = {"name", "kind", "figure", "readings", "demo_readings", "steps", "error", "down", "up"}


def _hopper(exp):
    from ..control import studies

    config = dict(exp.hopper)
    which = config.pop("configuration", "closest")
    if which not in ("closest", "seed"):
        raise ValueError(f"{exp.name}.hopper: configuration must be 'closest' or 'seed'; got {which!r}")
    if config:
        raise ValueError(f"{exp.name}.hopper: unknown keys {sorted(config)}; valid: ['configuration']")
    return studies.closest_seed_hopper() if which == "closest" else studies.seed_hopper()


def check_hopper_entries(exp):
    """Validate an experiment's hopper figures before any work."""
    from ..control.hopper import DAMPERS, STANCE_MOTORS

    if exp.hopper_figures:
        _hopper(exp)
    from .config import figure_entries

    for entry, where in figure_entries(exp, "hopper_figures", _KEYS, _KINDS):
        for key in ("readings", "demo_readings"):
            for pair in entry.get(key, []):
                if len(pair) != 2 or pair[0] not in STANCE_MOTORS or pair[1] not in DAMPERS:
                    raise ValueError(f"{where}: {key} holds [stance_motor, damper] pairs from "
                                     f"{STANCE_MOTORS} and {DAMPERS}; got {pair!r}")


def run_hopper_figures(exp, out: Path, echo, demo: bool = False) -> list[dict]:
    """Regenerate the experiment's hopper figures into ``out``: PNG and NetCDF per figure and
    reading; one summary per figure and reading."""
    import matplotlib.pyplot as plt

    from ..control import studies
    from ..control.hopper import run
    from ..io import save
    from ..plot import hopper_overview, hopper_stance_forces

    base = _hopper(exp) if exp.hopper_figures else None
    summaries = []
    for entry in exp.hopper_figures:
        kind, name = entry["kind"], entry["name"]
        readings = entry.get("demo_readings" if demo and "demo_readings" in entry else "readings",
                             [[base.stance_motor, base.damper]])
        if kind == "sensing":
            t0 = time.perf_counter()
            error = float(entry.get("error", 0.03))
            beta, err, rel = studies.sensing_error_curve(error=error)
            k = int(np.nanargmax(err))
            fig, ax = plt.subplots(figsize=(5, 3.5))
            ax.plot(beta, err, color="k")
            ax.set_xlabel("β [deg]")
            ax.set_ylabel("e_Fleg [N]")
            ax.set_title(f"{entry.get('figure', '')}: {100 * error:+g} % on β", fontsize="small")
            fig.tight_layout()
            fig.savefig(out / f"{name}.png", dpi=110)
            plt.close(fig)
            import xarray as xr

            save(xr.Dataset({"force_error": ("beta", err, {"units": "N"}),
                             "relative_error": ("beta", rel)},
                            coords={"beta": ("beta", beta, {"units": "deg"})},
                            attrs={"error": error, "figure": entry.get("figure", "")}), out / f"{name}.nc")
            for motor, damper in readings:
                h = base.replace(stance_motor=motor, damper=damper)
                tolerated = studies.tolerated_sensing_error(h)
                text = (f"{name} ({motor}, {damper}): leg-force error at most {err[k]:.4f} N "
                        f"({100 * rel[k]:.1f} %) at β = {beta[k]:.0f}°; apex-speed error tolerated "
                        f"±{100 * tolerated:.1f} %")
                echo(text)
                summaries.append({"map": f"{name}_{motor}_{damper}", "text": text,
                                  "seconds": time.perf_counter() - t0, "max_force_error": float(err[k]),
                                  "beta_at_max": float(beta[k]), "tolerated_error": tolerated})
            continue
        for motor, damper in readings:
            t0 = time.perf_counter()
            h = base.replace(stance_motor=motor, damper=damper)
            label = f"{name}_{motor}_{damper}"
            if kind == "step_study":
                result = studies.step_study(h, down=float(entry.get("down", -0.015)),
                                            up=float(entry.get("up", 0.015)))
                fig = hopper_overview(result)
                fig.suptitle(f"{entry.get('figure', '')}: {motor} motor, {damper} damper — "
                             f"{result.status.name}", fontsize="small")
            else:
                result = run(h, *studies.START, steps=int(entry.get("steps", 200)))
                last = int((result.steps.status.values == 0).sum()) - 1
                fig = hopper_stance_forces(result, step=max(last, 0))
                fig.axes[0].set_title(f"{entry.get('figure', '')}: {motor} motor, {damper} damper, "
                                      f"stance {max(last, 0)} — {result.status.name}", fontsize="small")
            fig.tight_layout()
            fig.savefig(out / f"{label}.png", dpi=110)
            plt.close(fig)
            save(result.steps, out / f"{label}_steps.nc")
            s = result.steps
            ok = int((s.status.values == 0).sum())
            summary = {"map": label, "seconds": time.perf_counter() - t0, "steps": ok,
                       "status": result.status.name}
            text = f"{label}: {result.status.name} after {ok} steps"
            if kind == "step_study":
                summary["distance"] = float(s.apex_x.values[-1])
                text += f", to x = {summary['distance']:.2f} m"
            elif ok:
                tr = result.trajectory
                st = tr.where((tr.phase == 1) & (tr.step == ok - 1), drop=True)
                ratio = float(np.abs(st.spring_force + st.damper_force).max() / np.abs(st.leg_force).max())
                summary["hip_force_ratio"] = ratio
                text += f"; hip forces {ratio:.2g} of the leg force in the last stance"
            summary["text"] = text + f" ({summary['seconds']:.1f} s)"
            echo(summary["text"])
            summaries.append(summary)
    return summaries
