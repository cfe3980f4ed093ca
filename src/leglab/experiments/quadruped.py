"""The bounding quadruped's figures as built-in experiments (docs/quadruped.md).

An experiment's ``[quadruped]`` table picks the quadruped (``preset = "scout"`` or
``"cheetah"``, and any of its parameters, angles as ``*_deg``) and each
``[[quadruped_figures]]`` entry makes one figure:

Each may change the quadruped (``changes``, angles as ``*_deg``).

- ``kind = "gait"``: a gait found from ``guess`` (the apex: ``apex_height``, ``speed``,
  ``pitch_deg``, ``pitch_rate_deg``; ``period``), its stride drawn, its multipliers;
- ``"bound_branches"``: at each of ``angles_deg`` (``demo_angles_deg``) the two-flight bound
  (hind stance, flight, front stance, flight) searched in ``box`` and continued in the energy
  over ``energy`` (J): its largest multiplier against its speed, the speeds where it is stable;
- ``"angle_map"``: steps to fall over the front × hind touchdown angles (``angles_deg = [start,
  stop, num]``) from a gait's apex (``guess``);
- ``"pronk_reduction"``: each design of ``designs`` (a ``[model]`` table of the one-leg runner
  each, with ``start = [y0, vx0]``) as the quadruped's two leg pairs, its pronk along the pitch
  inertia J (``inertias = [start, stop, num]``) against the runner (the seed's reduction);
- ``"gait_map"``: the gait found from ``guess`` at each point of a two-parameter ``sweep``
  (``{name = [start, stop, num]}``, angles as ``*_deg``; ``demo_sweep``): where it is stable,
  its largest multiplier and its pitch amplitude;
- ``"robustness"``: a gait's basin along its apex height (:func:`leglab.basin_extent`) and its
  mean first-passage time on rough ground of σ = ``sigma_fraction`` × L0
  (:func:`leglab.rough_ground`, ``trials`` runs of at most ``max_steps`` apexes).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

_KINDS = ("gait", "bound_branches", "angle_map", "pronk_reduction", "gait_map", "robustness")
_KEYS = {"name", "kind", "figure", "changes", "guess", "period", "angles_deg", "demo_angles_deg", "box", "energy",
         "max_steps", "designs", "inertias", "demo_inertias", "steps", "sweep", "demo_sweep", "sigma_fraction",
         "trials"}
_PRESETS = ("scout", "cheetah")


def _quadruped(exp):
    """The experiment's quadruped (degrees converted, validated)."""
    import leglab

    from .config import check_numbers

    config = dict(exp.quadruped)
    preset = config.pop("preset", "scout")
    if preset not in _PRESETS:
        raise ValueError(f"{exp.name}.quadruped: preset must be one of {_PRESETS}; got {preset!r}")
    check_numbers(config, f"{exp.name}.quadruped")
    changes = {}
    for key, value in config.items():
        if key.endswith("_deg"):
            changes[key[:-4]] = math.radians(value)
        else:
            changes[key] = value
    base = leglab.scout_quadruped() if preset == "scout" else leglab.cheetah_quadruped()
    try:
        return base.replace(**changes) if changes else base
    except ValueError as err:
        raise ValueError(f"{exp.name}.quadruped: {err}") from None


def _changed(q, entry, where):
    """The quadruped with the entry's ``changes`` (angles as ``*_deg``)."""
    from .config import check_numbers

    changes = dict(entry.get("changes", {}))
    check_numbers(changes, f"{where}.changes")
    changes = {(k[:-4] if k.endswith("_deg") else k): (math.radians(v) if k.endswith("_deg") else v)
               for k, v in changes.items()}
    try:
        return q.replace(**changes) if changes else q
    except ValueError as err:
        raise ValueError(f"{where}.changes: {err}") from None


def _guess(entry, where):
    guess = dict(entry.get("guess", {}))
    out = {}
    for key in ("apex_height", "speed", "pitch_deg", "pitch_rate_deg"):
        if key not in guess:
            raise ValueError(f"{where}.guess needs apex_height, speed, pitch_deg and pitch_rate_deg; "
                             f"{key} is missing")
        value = guess.pop(key)
        out[key[:-4] if key.endswith("_deg") else key] = math.radians(value) if key.endswith("_deg") else value
    if guess:
        raise ValueError(f"{where}.guess: unknown keys {sorted(guess)}")
    return out


def _designs(entry, where):
    """The designs of a ``pronk_reduction`` entry: (name, runner, (y0, vx0)) each."""
    from .config import build_model

    out = []
    for k, design in enumerate(entry.get("designs", [])):
        design = dict(design)
        name = design.pop("name", f"design{k}")
        start = design.pop("start", None)
        if not (isinstance(start, list) and len(start) == 2):
            raise ValueError(f"{where}.designs[{k}] ({name}): start must be [y0, vx0] (m, m/s); got {start!r}")
        out.append((name, build_model(design, f"{where}.designs[{k}] ({name})"), tuple(map(float, start))))
    if not out:
        raise ValueError(f"{where}: a pronk_reduction needs designs")
    return out


def check_quadruped_entries(exp):
    """Validate an experiment's quadruped figures before any work."""
    from .config import check_number, figure_entries

    if not exp.quadruped_figures:
        return
    _quadruped(exp)
    for entry, where in figure_entries(exp, "quadruped_figures", _KEYS, _KINDS):
        kind = entry["kind"]
        _changed(_quadruped(exp), entry, where)
        if kind in ("gait", "angle_map", "gait_map", "robustness"):
            _guess(entry, where)
        if kind == "gait_map":
            for key in ("sweep", "demo_sweep"):
                for axis, bounds in entry.get(key, {}).items():
                    if not (isinstance(bounds, list) and len(bounds) == 3):
                        raise ValueError(f"{where}.{key}.{axis} must be [start, stop, num]; got {bounds!r}")
                    check_number(bounds[2], f"{where}.{key}.{axis}[2] (num)", integer=True)
            if len(entry.get("sweep", {})) != 2:
                raise ValueError(f"{where}: a gait_map needs a sweep of two axes")
        if kind == "pronk_reduction":
            _designs(entry, where)
        for key in ("angles_deg", "inertias", "demo_inertias") if kind != "bound_branches" else ():
            if key in entry:
                value = entry[key]
                if not (isinstance(value, list) and len(value) == 3):
                    raise ValueError(f"{where}.{key} must be [start, stop, num]; got {value!r}")
                check_number(value[2], f"{where}.{key}[2] (num)", integer=True)
        if kind == "bound_branches":
            for key in ("angles_deg", "energy", "box"):
                if key not in entry:
                    raise ValueError(f"{where}: a bound_branches figure needs {key}")


def run_quadruped_figures(exp, out: Path, echo, demo: bool = False) -> list[dict]:
    """Make the experiment's quadruped figures in ``out``: PNG and NetCDF each, one summary
    (or one per design) each."""
    if not exp.quadruped_figures:
        return []
    base = _quadruped(exp)
    summaries = []
    for entry in exp.quadruped_figures:
        run = {"gait": _gait_figure, "bound_branches": _bound_branches, "angle_map": _angle_map,
               "pronk_reduction": _pronk_reduction, "gait_map": _gait_map,
               "robustness": _robustness}[entry["kind"]]
        where = f"{exp.name}.{entry['name']}"
        for summary in run(_changed(base, entry, where), entry, Path(out), demo, where):
            echo("  " + summary["text"])
            summaries.append(summary)
    return summaries


def _gait_text(gait):
    mu = sorted(np.abs(gait.multipliers[~gait.trivial]), reverse=True)
    s = gait.state
    return (f"apex {s['apex_height']:.4f} m, {s['speed']:.4f} m/s, pitch {math.degrees(s['pitch']):.2f}°, "
            f"pitch rate {math.degrees(s['pitch_rate']):.1f}°/s; {gait.contact_sequence}; "
            f"|μ| {', '.join(f'{m:.3f}' for m in mu)} ({'stable' if gait.stable else 'unstable'})")


def _gait_figure(q, entry, out, demo, where):
    import matplotlib.pyplot as plt

    import leglab

    from ..io import save_result

    t0 = time.perf_counter()
    guess = _guess(entry, where)
    period = int(entry.get("period", 1))
    gait = leglab.find_gait(q, **guess, period=period)
    if not gait.converged:
        return [{"map": entry["name"], "text": f"{entry['name']}: no gait from the guess ({gait.status})",
                 "seconds": time.perf_counter() - t0}]
    x = gait.coordinates
    tr = leglab.simulate(q, x[0], x[2], steps=period, pitch=x[1], pitch_rate=x[3])
    fig = leglab.plot.quadruped_stride(tr, title=f"{entry.get('figure', '')}: {gait.contact_sequence}")
    fig.savefig(out / f"{entry['name']}.png", dpi=110)
    plt.close(fig)
    save_result(tr.to_xarray(), out / f"{entry['name']}.nc")
    return [{"map": entry["name"], "seconds": time.perf_counter() - t0,
             "text": f"{entry['name']}: {_gait_text(gait)}; pitch amplitude {math.degrees(tr.pitch_amplitude):.2f}°",
             "apex_height": x[0], "speed": x[2], "pitch_rate": x[3], "spectral_radius": gait.spectral_radius,
             "pitch_amplitude": math.degrees(tr.pitch_amplitude)}]


def two_flight_bound(q, box, *, starts=4000, tries=16, seed=0):
    """The two-flight bound of ``q`` (period 2: hind stance, flight, front stance, flight)
    nearest to stable among those :func:`~leglab.quadruped.studies.bound_search` finds in
    ``box`` (ranges of apex height, speed, pitch, pitch rate), or None."""
    from ..quadruped.studies import bound_search

    found = bound_search(q, box[0], box[1], box[2], box[3], starts=starts, tries=tries, seed=seed)
    two = [g for g in found if g.period == 2 and set(g.contact_sequence.split(", ")) == {"flight", "F", "H"}]
    return two[0] if two else None


def _bound_branches(q, entry, out, demo, where):
    import matplotlib.pyplot as plt
    import xarray as xr

    import leglab

    from ..io import save_result

    t0 = time.perf_counter()
    angles = entry.get("demo_angles_deg", entry["angles_deg"]) if demo else entry["angles_deg"]
    lo, hi = map(float, entry["energy"])
    box = [tuple(map(float, r)) for r in entry["box"]]
    box[2] = tuple(math.radians(v) for v in box[2])  # pitch, pitch rate: degrees in the file
    box[3] = tuple(math.radians(v) for v in box[3])
    fig, ax = plt.subplots(figsize=(6, 4))
    rows, parts = [], []
    stable_speeds, stable_angles = [], []
    for angle_deg in angles:
        qa = q.replace(angle=math.radians(angle_deg))
        bound = two_flight_bound(qa, box)
        if bound is None:
            rows.append(f"{angle_deg:g}°: no two-flight bound in the box")
            continue
        pts = []
        for end in (lo, hi):
            branch = leglab.continue_gait(bound, qa, "energy", end)
            p = branch.points
            order = slice(None, None, -1) if end == lo else slice(1, None)
            pts.append(p.isel(point=np.arange(p.sizes["point"])[order]))
        p = xr.concat(pts, "point")
        speed, radius = p.speed.values, p.spectral_radius.values
        ax.plot(speed, radius, "-", label=f"α = {angle_deg:g}°")
        stable = radius < 1.0
        if stable.any():
            stable_speeds += [float(speed[stable].min()), float(speed[stable].max())]
            stable_angles.append(float(angle_deg))
            rows.append(f"{angle_deg:g}°: stable for {speed[stable].min():.3g}–{speed[stable].max():.3g} m/s "
                        f"(least |μ| {radius.min():.3f})")
        else:
            rows.append(f"{angle_deg:g}°: unstable at every speed reached {speed.min():.3g}–{speed.max():.3g} m/s "
                        f"(least |μ| {radius.min():.3f})")
        parts.append(xr.Dataset({"speed": ("point", speed, {"units": "m/s"}),
                                 "apex_height": ("point", p.apex_height.values, {"units": "m"}),
                                 "pitch_rate": ("point", p.pitch_rate.values, {"units": "rad/s"}),
                                 "energy": ("point", p.energy.values, {"units": "J"}),
                                 "spectral_radius": ("point", radius),
                                 "stable": ("point", stable.astype(float))},
                                coords={"point": np.arange(speed.size)})
                     .expand_dims(angle=[math.radians(angle_deg)]))
    _save_multipliers(fig, ax, "forward speed at the apex [m/s]", "largest multiplier |μ|",
                      f"{entry.get('figure', '')}: the two-flight bound along its energy",
                      out / f"{entry['name']}.png")
    if parts:
        ds = xr.concat(parts, "angle", join="outer")
        ds["angle"].attrs.update(units="rad", long_name="both legs' touchdown angle")
        ds.attrs.update(model=repr(q), kind="bound branches in the energy")
        save_result(ds, out / f"{entry['name']}.nc")
    summary = {"map": entry["name"], "seconds": time.perf_counter() - t0,
               "text": f"{entry['name']}: " + "; ".join(rows)}
    if stable_speeds:
        summary["stable_speed_range"] = (min(stable_speeds), max(stable_speeds), "m/s")
        summary["stable_angle_range"] = (min(stable_angles), max(stable_angles), "deg")
    return [summary]


def _angle_map(q, entry, out, demo, where):
    import matplotlib.pyplot as plt

    import leglab

    from ..io import save_result

    t0 = time.perf_counter()
    gait = leglab.find_gait(q, **_guess(entry, where), period=int(entry.get("period", 1)))
    start, stop, num = entry.get("angles_deg", [65.0, 80.0, 101])
    n = max(5, int(num) // 5) if demo else int(num)
    angles = np.radians(np.linspace(float(start), float(stop), n))
    x = gait.coordinates if gait.converged else np.array([*_guess(entry, where).values()])
    cap = int(entry.get("max_steps", 10))
    ds = leglab.stability_map(q, {"front_angle": angles, "hind_angle": angles}, apex_height=x[0],
                              speed=x[2], start={"pitch": x[1], "pitch_rate": x[3]}, max_steps=cap,
                              progress=False)
    save_result(ds, out / f"{entry['name']}.nc")
    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    mesh = ax.pcolormesh(np.degrees(angles), np.degrees(angles), ds.steps.values.T, shading="nearest",
                         cmap="viridis")
    fig.colorbar(mesh, ax=ax, label=f"apexes before the fall (of {cap})")
    ax.plot(math.degrees(q.front_angle), math.degrees(q.hind_angle), "r+", ms=12, label="the gait")
    ax.set_xlabel("front touchdown angle α_f [deg]")
    ax.set_ylabel("hind touchdown angle α_h [deg]")
    ax.set_title(f"{entry.get('figure', '')}: from the gait's apex", fontsize="small")
    ax.legend(fontsize="x-small")
    fig.tight_layout()
    fig.savefig(out / f"{entry['name']}.png", dpi=110)
    plt.close(fig)
    lasting = int((ds.steps == cap).sum())
    return [{"map": entry["name"], "seconds": time.perf_counter() - t0, "lasting_points": lasting,
             "text": f"{entry['name']}: {n} × {n} touchdown angles {start:g}–{stop:g}°: {lasting} points run "
                     f"{cap} apexes from the gait's apex"}]


def _settled(runner, y0, vx0, steps: int = 60):
    """Where the runner's apexes settle from the start y0, vx0 (its first apex after
    ``steps`` apexes, or the start's apex where it falls first): a guess for its gait."""
    energy = runner.energy(y0, vx0)
    y, v = y0, float(runner.speed_at(y0, energy))
    run = runner.section_map([[y, v]], steps=steps)
    if np.all(np.isfinite(run.states[0])):
        y, v = map(float, run.states[0])
    return y, v


def _pronk_reduction(q, entry, out, demo, where):
    import matplotlib.pyplot as plt

    import leglab

    from ..io import save_result
    from ..quadruped.studies import pronk_reduction

    start, stop, num = entry.get("demo_inertias" if demo and "demo_inertias" in entry else "inertias",
                                 [0.6, 2.0, 57])
    inertias = np.round(np.linspace(float(start), float(stop), int(num)), 6)
    fig, ax = plt.subplots(figsize=(6, 4))
    summaries = []
    for name, runner, (y0, v0) in _designs(entry, where):
        t0 = time.perf_counter()
        gait = leglab.find_gait(runner, *_settled(runner, y0, v0))
        label = f"{entry['name']}_{name}"
        if not gait.converged:
            summaries.append({"map": label, "seconds": time.perf_counter() - t0,
                              "text": f"{label}: Newton finds no gait of the one-leg runner from where it settles (y0 {y0:g} m, vx0 {v0:g} m/s)"})
            continue
        quad = q.replace(front_leg=runner.leg, hind_leg=runner.leg, angle=runner.angle_of_attack,
                         front_touchdown_length=runner.touchdown_length,
                         hind_touchdown_length=runner.touchdown_length, mass=2 * runner.mass)
        red = pronk_reduction(quad, gait, inertias)
        save_result(red, out / f"{label}.nc")
        (line,) = ax.plot(red.dimensionless_inertia, red.spectral_radius, "-", label=name)
        lam = red.attrs["runner_multiplier"]
        ax.axhline(abs(lam), color=line.get_color(), ls="--", lw=0.8)
        window = (red.attrs["stable_from"], red.attrs["stable_to"])
        where_stable = (f"stable for J in [{window[0]:.3f}, {window[1]:.3f}]"
                        if math.isfinite(window[0]) else "stable at no J of the grid")
        summary = {"map": label, "seconds": time.perf_counter() - t0,
                   "runner_multiplier": lam,
                   "text": f"{label}: the runner's gait (apex {gait.apex_height:.4f} m, {gait.speed:.3f} m/s, "
                           f"multiplier {lam:.3f}) is the quadruped's pronk at every J; {where_stable}"}
        if math.isfinite(window[0]):
            summary["stable_inertia_range"] = (window[0], window[1], "")
        summaries.append(summary)
    _save_multipliers(fig, ax, "dimensionless pitch inertia J = I/(m d_f d_h)",
                      "the pronk's largest multiplier |μ|",
                      f"{entry.get('figure', '')}: the pronk (solid) and its one-leg runner (dashed)",
                      out / f"{entry['name']}.png")
    return summaries


def _save_multipliers(fig, ax, xlabel, ylabel, title, path):
    """Finish and write a figure of multipliers' moduli: log scale, the unit circle's 1."""
    import matplotlib.pyplot as plt

    ax.axhline(1.0, color="k", ls=":", lw=1)
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize="small")
    ax.legend(fontsize="x-small")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _gait_map(q, entry, out, demo, where):
    import matplotlib.pyplot as plt

    import leglab

    from ..io import save_result

    t0 = time.perf_counter()
    guess = _guess(entry, where)
    axes = entry.get("demo_sweep", entry["sweep"]) if demo else entry["sweep"]
    sweep, labels = {}, []
    for axis, (start, stop, num) in axes.items():
        values = np.linspace(float(start), float(stop), int(num))
        name = axis[:-4] if axis.endswith("_deg") else axis
        sweep[name] = np.radians(values) if axis.endswith("_deg") else values
        unit = q.parameters[name].unit if name in q.parameters else \
            next(c.unit for c in q.section if c.name == name)
        guess_of = " of Newton's guess" if name not in q.parameters else ""
        labels.append((name, values, f"{name.replace('_', ' ')}{guess_of} [{'deg' if axis.endswith('_deg') else unit}]"))
    start = {k: v for k, v in guess.items() if k not in sweep}
    ds = leglab.stability_map(q, sweep, method="gait", period=int(entry.get("period", 1)),
                              apex_height=start.pop("apex_height", None), speed=start.pop("speed", None),
                              start=start, progress=False)
    save_result(ds, out / f"{entry['name']}.nc")
    (xn, xv, xl), (yn, yv, yl) = labels
    fig, (left, right) = plt.subplots(1, 2, figsize=(9.5, 4), sharey=True)
    radius = np.where(ds.converged.values == 1, ds.spectral_radius.values, np.nan)
    mesh = left.pcolormesh(xv, yv, np.log10(radius).T, shading="nearest", cmap="coolwarm", vmin=-1, vmax=1)
    fig.colorbar(mesh, ax=left, label="log10 |μ|max (blue: stable)")
    amplitude = np.where(ds.stable.values == 1, np.degrees(ds.pitch_amplitude.values), np.nan)
    mesh = right.pcolormesh(xv, yv, amplitude.T, shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=right, label="pitch amplitude of the stable gaits [deg]")
    for ax in (left, right):
        ax.set_xlabel(xl)
    left.set_ylabel(yl)
    left.set_title(f"{entry.get('figure', '')}", fontsize="small")
    fig.tight_layout()
    fig.savefig(out / f"{entry['name']}.png", dpi=110)
    plt.close(fig)
    stable = ds.stable.values == 1
    summary = {"map": entry["name"], "seconds": time.perf_counter() - t0,
               "stable_fraction": float(stable.mean())}
    text = (f"{entry['name']}: {int((ds.converged.values == 1).sum())} of {stable.size} points have a gait, "
            f"{int(stable.sum())} stable")
    if stable.any():
        for name, values, _ in labels:
            along = stable.any(axis=1 - list(sweep).index(name))
            summary[f"{name}_range"] = (float(values[along].min()), float(values[along].max()), "")
            text += f"; {name} {values[along].min():.4g}–{values[along].max():.4g}"
        text += (f"; pitch amplitude up to {np.nanmax(amplitude):.2f}°")
    summary["text"] = text
    return [summary]


def _robustness(q, entry, out, demo, where):
    import xarray as xr

    import leglab

    from ..io import save_result

    t0 = time.perf_counter()
    gait = leglab.find_gait(q, **_guess(entry, where), period=int(entry.get("period", 1)))
    if not gait.converged:
        return [{"map": entry["name"], "seconds": time.perf_counter() - t0,
                 "text": f"{entry['name']}: no gait from the guess ({gait.status})"}]
    extent = leglab.basin_extent(q, gait)
    L = max(q.front_touchdown_length, q.hind_touchdown_length)
    sigma = float(entry.get("sigma_fraction", 0.01)) * L
    trials = int(entry.get("trials", 200)) // (4 if demo else 1)
    rough = leglab.rough_ground(q, gait, sigma=sigma, trials=max(trials, 20),
                                max_steps=int(entry.get("max_steps", 100)))
    clearance = min(gait.coordinates[0] + q.front_distance * math.sin(gait.coordinates[1])
                    - q.front_touchdown_length * math.sin(q.front_angle),
                    gait.coordinates[0] - q.hind_distance * math.sin(gait.coordinates[1])
                    - q.hind_touchdown_length * math.sin(q.hind_angle))
    import matplotlib.pyplot as plt

    from ..plot import first_passage

    ax = first_passage(rough, title=f"{entry.get('figure', '')}: rough ground, σ {1e3 * sigma:.1f} mm")
    ax.figure.tight_layout()
    ax.figure.savefig(out / f"{entry['name']}.png", dpi=110)
    plt.close(ax.figure)
    save_result(xr.Dataset({"rough_steps": rough.steps, "rough_status": rough.status},
                           attrs={"basin_up": extent.up, "basin_down": extent.down, "mfpt": rough.attrs["mfpt"],
                                  "sigma": sigma, "foot_clearance": clearance, "model": repr(q)}),
                out / f"{entry['name']}.nc")
    text = (f"{entry['name']}: {gait.contact_sequence} ({'stable' if gait.stable else 'unstable'}); basin in the "
            f"apex height +{1e3 * extent.up:.1f} / −{1e3 * extent.down:.1f} mm; the held feet clear the ground by "
            f"{1e3 * clearance:.1f} mm at the apex; rough ground σ {1e3 * sigma:.1f} mm: mean first-passage "
            f"{rough.attrs['mfpt']:.3g} apexes (of {int(entry.get('max_steps', 100))})")
    return [{"map": entry["name"], "seconds": time.perf_counter() - t0, "text": text,
             "basin_up": extent.up, "basin_down": extent.down, "mfpt": float(rough.attrs["mfpt"]),
             "foot_clearance": clearance}]
