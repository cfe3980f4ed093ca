"""The ``leglab`` command line: parse, call the library, save NetCDF + PNG, summarise.

Angles are in degrees here (``--alpha-deg``); the library takes radians.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path
from typing import Annotated, Optional

import typer

def _after_command(*_args, **_kwargs):
    """After every command: one that wrote a partial result (stopped by Ctrl-C) exits with
    status 130, as an interrupted program does, naming what it wrote."""
    from .io import partial_results

    written = partial_results()
    if written:
        typer.echo("interrupted: partial results written to " + ", ".join(map(str, written)), err=True)
        raise typer.Exit(130)


app = typer.Typer(help="leglab: stability of compliant legs for running robots.",
                  no_args_is_help=True, add_completion=False, result_callback=_after_command,
                  rich_markup_mode=None)  # help texts are plain: "[deg]" is a unit, not markup


def main() -> None:
    """The ``leglab`` command: :data:`app`, where a run stopped by Ctrl-C ends with status 130
    and says so, wherever it was stopped (a sweep returns what it computed, and the command
    writes it beside any complete result; elsewhere click would say "Aborted!" and exit 1)."""
    import signal
    import sys

    interrupted = []
    default = signal.getsignal(signal.SIGINT)

    def on_interrupt(signum, frame):
        interrupted.append(True)
        if callable(default):
            default(signum, frame)  # (Python's own handler: raises KeyboardInterrupt)
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, on_interrupt)
    try:
        app()
        code = 0
    except SystemExit as done:
        code = done.code
    if interrupted and code in (0, 1, None):
        typer.echo("interrupted", err=True)
        code = 130
    sys.exit(code)


def _writable_out(ctx: typer.Context, path: Path) -> Path:
    """--out, made, probed for writing and locked (``.leglab.lock`` in it, until the command
    ends) when the command line is read: a folder that cannot take the results, or that
    another run is writing into, fails the command before any work."""
    from .io import lock, writable_folder

    if ctx.resilient_parsing:  # (shell completion)
        return path
    try:
        path = writable_folder(path, "--out")
        held = lock(path / ".leglab.lock", f"--out {str(path)!r}")
    except ValueError as err:
        raise typer.BadParameter(str(err)) from None
    ctx.call_on_close(held.release)
    return path


Out = Annotated[Path, typer.Option("--out", "-o", help="Output folder (made if missing).",
                                   callback=_writable_out)]


def _model_options(leg, rest_length, stiffness, k10, spring_stiffness, nu2, d14, preload, mass,
                   alpha_deg, touchdown_length, liftoff_length):
    config = {"leg": leg, "rest_length": rest_length, "stiffness": stiffness, "k10": k10,
              "spring_stiffness": spring_stiffness, "nu2": nu2, "d14": d14, "preload": preload,
              "mass": mass, "angle_of_attack_deg": alpha_deg, "touchdown_length": touchdown_length,
              "liftoff_length": liftoff_length}
    return {k: v for k, v in config.items() if v is not None}


def _version(value: bool):
    if value:
        from ._version import __version__

        typer.echo(f"leglab {__version__}")
        raise typer.Exit()


@app.callback()
def _main(version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                                help="Print leglab's version and exit.")] = False):
    """leglab: stability of compliant legs for running robots."""


#: how the command line names the model flags that the config calls otherwise
FLAG_NAMES = {"angle_of_attack_deg": "--alpha-deg"}


def _fail(err: Exception):
    typer.secho(f"error: {err}", fg="red", err=True)
    raise typer.Exit(2)


# shared model flags ----------------------------------------------------------
Leg = Annotated[str, typer.Option(help="Leg model: telescopic or pantograph.")]
RestLength = Annotated[Optional[float], typer.Option(help="Leg rest length L0 [m].")]
Stiffness = Annotated[Optional[float], typer.Option(help="Telescopic leg stiffness k [N/m].")]
K10 = Annotated[Optional[float], typer.Option(help="Stiffness at 10 % compression k10% [N/m].")]
K10Default500 = Annotated[Optional[float], typer.Option(
    help="Stiffness at 10 % compression k10% [N/m]; default 500 unless a stiffness is given.")]
K10Default700 = Annotated[Optional[float], typer.Option(
    help="Stiffness at 10 % compression k10% [N/m]; default 700 unless a stiffness is given.")]
Spring = Annotated[Optional[float], typer.Option(help="Pantograph spring stiffness c_spring [N/m].")]
Nu2 = Annotated[Optional[float], typer.Option(help="Pantograph shank fraction ν2.")]
D14 = Annotated[Optional[float], typer.Option(help="Pantograph spring attachment d14 (fraction of L0).")]
Preload = Annotated[Optional[float], typer.Option(help="Spring preload, fraction of d0 (0.02 = 2 %).")]
Mass = Annotated[float, typer.Option(help="Body mass [kg].")]
AlphaDeg = Annotated[Optional[float], typer.Option("--alpha-deg", help="Angle of attack [deg].")]
Ltd = Annotated[Optional[float], typer.Option(help="Touchdown leg length [m] (default L0).")]
Llo = Annotated[Optional[float], typer.Option(help="Lift-off leg length [m] (default L0).")]


def _parse_axis(text: str):
    """``name=start:stop:num`` → (name, values); ``num`` a whole number >= 1."""
    import numpy as np

    try:
        name, rng = text.split("=", 1)
        start, stop, num = rng.split(":")
        start, stop, num = float(start), float(stop), int(num)
    except ValueError:
        raise ValueError(f"--sweep must look like 'angle_of_attack_deg=40:90:100'; got {text!r}") from None
    if num < 1:
        raise ValueError(f"--sweep {name.strip()}: num must be >= 1 (points on the axis); got {num}")
    return name.strip(), np.linspace(start, stop, num)


Scheduler = Annotated[Optional[str], typer.Option(
    "--scheduler", envvar="DASK_SCHEDULER_ADDRESS",
    help="Address of a Dask scheduler (tcp://host:8786) whose workers run the maps; "
         "default: this machine's threads.")]


@app.command("map")
def map_command(
    experiment: Annotated[Optional[Path], typer.Argument(help="Experiment TOML file (instead of flags).")] = None,
    sweep: Annotated[Optional[list[str]], typer.Option(help="Axis 'name=start:stop:num' (degrees as *_deg); 1-3 times.")] = None,
    method: Annotated[str, typer.Option(help="steps_to_fall or apex_map.")] = "steps_to_fall",
    speed: Annotated[Optional[float], typer.Option(help="Start apex speed vx0 [m/s].")] = None,
    apex_height: Annotated[Optional[float], typer.Option(help="Start apex height y0 [m] (default L0).")] = None,
    max_steps: Annotated[int, typer.Option(help="Step cap for steps_to_fall.")] = 25,
    leg: Leg = "telescopic", rest_length: RestLength = None, stiffness: Stiffness = None,
    k10: K10 = None, spring_stiffness: Spring = None, nu2: Nu2 = None, d14: D14 = None,
    preload: Preload = None,
    mass: Annotated[Optional[float], typer.Option(help="Body mass [kg] (default 80).")] = None,
    alpha_deg: Annotated[Optional[float], typer.Option("--alpha-deg", help="Angle of attack [deg] (default 68).")] = None,
    touchdown_length: Ltd = None, liftoff_length: Llo = None,
    out: Out = Path("out"), scheduler: Scheduler = None,
    yes: Annotated[bool, typer.Option("--yes", help="Run a map whose results would take over 1 GiB.")] = False,
):
    """Compute a stability map from flags or a TOML experiment file.

    A map of over a million points says how large it is and how long it may take before it
    starts; one whose results would take over 1 GiB runs only with --yes.

    Without model flags this is the Seyfarth et al. (2002) reference runner:
    telescopic leg, L0 = 1 m, k = 20 kN/m, m = 80 kg, α0 = 68°.
    """
    from .experiments import _format_summary, summarize
    from .io import is_partial, save_result
    from .plot import stable_region, steps_map
    from .sweep.backends import connected

    try:
        with connected(scheduler) as client:
            ds, t0 = _map(experiment, sweep, method, speed, apex_height, max_steps, out, client, yes,
                          dict(leg=leg, rest_length=rest_length, stiffness=stiffness, k10=k10,
                               spring_stiffness=spring_stiffness, nu2=nu2, d14=d14, preload=preload,
                               mass=mass, alpha_deg=alpha_deg, touchdown_length=touchdown_length,
                               liftoff_length=liftoff_length))
    except ValueError as err:
        _fail(err)
    if ds is None:
        return
    target = save_result(ds, out / "map.nc")  # (a partial map beside a complete one, never over it)
    import matplotlib

    matplotlib.use("Agg")
    if len(ds.dims) <= 2:
        ax = steps_map(ds) if method == "steps_to_fall" else stable_region(ds)
        ax.figure.tight_layout()
        ax.figure.savefig(target.with_suffix(".png"), dpi=110)
    summary = {"map": "map", "seconds": time.perf_counter() - t0, **summarize(ds)}
    typer.echo(_format_summary(summary))
    typer.echo(f"wrote {target}")
    if is_partial(ds):
        typer.echo(f"interrupted: {int(ds.attrs.get('points_done', 0)):,} of {ds.attrs.get('points', '?')} "
                   f"points computed (the rest marked not computed); {out / 'map.nc'} was left as it was",
                   err=True)


def _map(experiment, sweep, method, speed, apex_height, max_steps, out, client, yes, flags):
    """The map command's work: an experiment file run into ``out`` (returns None, None), or
    the map from the flags' runner and its start time."""
    from .experiments import build_model, load_experiment, run_experiment, to_si
    from .sweep import stability_map

    if experiment is not None:
        exp = load_experiment(experiment)
        typer.echo(f"{exp.title} — {exp.figure}")
        run_experiment(exp, out, echo=typer.echo, client=client)
        return None, None
    if not sweep:
        raise ValueError("give an experiment file or at least one --sweep axis")
    parsed = [_parse_axis(s) for s in sweep]
    names = [name for name, _ in parsed]
    for name in set(names):
        if names.count(name) > 1:
            raise ValueError(f"--sweep {name} is given {names.count(name)} times; sweep each parameter once")
    axes = to_si(dict(parsed), "--sweep")
    for flag, value in flags.items():  # a fixed value beside a sweep of the same parameter
        si = "angle_of_attack" if flag == "alpha_deg" else flag[:-4] if flag.endswith("_deg") else flag
        if value is not None and si in axes:
            option = "--" + ("alpha-deg" if flag == "alpha_deg" else flag.replace("_", "-"))
            raise ValueError(f"{option} {value:g} is given and {si} is swept; give one or the other")
    flags = flags | {"mass": 80.0 if flags["mass"] is None else flags["mass"],
                     "alpha_deg": 68.0 if flags["alpha_deg"] is None else flags["alpha_deg"]}
    config = _model_options(**(flags | {"rest_length": flags["rest_length"] or 1.0}))
    for name, values in axes.items():  # a swept leg parameter needs no flag of its own
        if name in ("stiffness", "k10", "spring_stiffness", "nu2", "d14", "preload", "rest_length"):
            config.setdefault(name, float(values[0]))
    if flags["leg"] == "telescopic" and "stiffness" not in config and "k10" not in config:
        config["stiffness"] = 20e3  # the Seyfarth et al. 2002 reference leg
    model = build_model(config, "model flags", FLAG_NAMES)
    _estimate(axes, method, max_steps, yes)
    t0 = time.perf_counter()
    return stability_map(model, axes, method=method, speed=speed, apex_height=apex_height,
                         max_steps=max_steps, client=client), t0


#: a map of more points than this says how large it is before it starts
ESTIMATE_POINTS = 1_000_000
#: a map whose results would take more than this many bytes runs only with --yes
CONFIRM_BYTES = 2**30
#: a planning figure for the time bound: a step in a batch costs about this (s) on the
#: two-core development machine (docs/performance.md has the measured range)
STEP_SECONDS = 1e-6


def _estimate(axes, method, max_steps, yes):
    """Before a large map builds anything: its size, the memory its results take and a bound
    on its time (every start running max_steps steps); over CONFIRM_BYTES, it needs --yes."""
    import numpy as np

    from .sweep import METHODS

    if method not in METHODS:
        return  # (stability_map names the valid methods)
    points = int(np.prod([np.size(v) for v in axes.values()]))
    if points <= ESTIMATE_POINTS:
        return
    size = points * METHODS[method].bytes_per_point({"max_steps": int(max_steps)})
    bound = points * int(max_steps) * STEP_SECONDS
    text = (f"this map holds {points:,} points: {size / 2**20:,.0f} MiB of results, and at most about "
            f"{bound / 60:,.1f} min of work if every start runs {max_steps} steps")
    if size > CONFIRM_BYTES and not yes:
        raise ValueError(text + "; add --yes to run it (or use fewer points)")
    typer.echo(text, err=True)


def _runner(leg, rest_length, stiffness, k10, spring_stiffness, nu2, d14, preload, mass, alpha_deg,
            touchdown_length, liftoff_length):
    from .experiments import build_model

    return build_model(_model_options(leg, rest_length, stiffness, k10, spring_stiffness, nu2, d14,
                                      preload, mass, alpha_deg, touchdown_length, liftoff_length),
                       "model flags", FLAG_NAMES)


def _runner_with_defaults(model_flags, k10=500.0):
    """The runner of the commands whose defaults are the Cheetah pantograph's: ``k10`` is the
    command's default k10% where neither --k10 nor a stiffness is given (both given are
    refused, by build_model)."""
    flags = dict(model_flags)
    if flags["leg"] == "telescopic":  # the pantograph defaults do not apply
        flags["nu2"] = flags["d14"] = None
    if flags["k10"] is None and flags["stiffness"] is None and flags["spring_stiffness"] is None:
        flags["k10"] = k10
    return _runner(**flags)


def _energy(model, energy, speed, apex_height):
    if energy is not None:
        if speed is not None or apex_height is not None:
            given = " and ".join(f"--{n} {v:g}" for n, v in (("speed", speed), ("apex-height", apex_height))
                                 if v is not None)
            raise ValueError(f"give --energy, or --speed (with --apex-height), not both; got --energy "
                             f"{energy:g} and {given}")
        return energy
    if speed is None:
        raise ValueError("give --energy, or --speed (with --apex-height, default L0)")
    return float(model.energy(apex_height if apex_height is not None else model.leg.rest_length, speed))


@app.command("poincare")
def poincare_command(
    energy: Annotated[Optional[float], typer.Option(help="System energy E [J].")] = None,
    speed: Annotated[Optional[float], typer.Option(help="Apex speed [m/s] (with --apex-height) instead of E.")] = None,
    apex_height: Annotated[Optional[float], typer.Option(help="Apex height [m] for E (default L0).")] = None,
    samples: Annotated[int, typer.Option(help="Samples of the map.")] = 200,
    leg: Leg = "pantograph", rest_length: RestLength = 0.16, stiffness: Stiffness = None,
    k10: K10Default700 = None, spring_stiffness: Spring = None, nu2: Nu2 = 0.5, d14: D14 = 0.1,
    preload: Preload = None, mass: Mass = 0.5, alpha_deg: AlphaDeg = 65.0,
    touchdown_length: Ltd = None, liftoff_length: Llo = None, out: Out = Path("out"),
):
    """Apex return (Poincaré) map with its fixed points (seed Fig. 2.6)."""
    return _fixed_points(True, k10_default=700.0, **locals())


@app.command("fixed-points")
def fixed_points_command(
    energy: Annotated[Optional[float], typer.Option(help="System energy E [J].")] = None,
    speed: Annotated[Optional[float], typer.Option(help="Apex speed [m/s] (with --apex-height) instead of E.")] = None,
    apex_height: Annotated[Optional[float], typer.Option(help="Apex height [m] for E (default L0).")] = None,
    samples: Annotated[int, typer.Option(help="Samples of the map.")] = 200,
    leg: Leg = "pantograph", rest_length: RestLength = 0.16, stiffness: Stiffness = None,
    k10: K10Default500 = None, spring_stiffness: Spring = None, nu2: Nu2 = 0.5, d14: D14 = 0.1,
    preload: Preload = None, mass: Mass = 0.5, alpha_deg: AlphaDeg = 65.0,
    touchdown_length: Ltd = None, liftoff_length: Llo = None, out: Out = Path("out"),
):
    """All fixed points of the apex return map, with Floquet multipliers."""
    return _fixed_points(False, k10_default=500.0, **locals())


def _fixed_points(plot, energy, speed, apex_height, samples, out, k10_default, **model_flags):
    import numpy as np
    import xarray as xr

    from ._version import __version__
    from .io import save_result
    from .stability import fixed_points

    try:
        model = _runner_with_defaults(model_flags, k10_default)
        E = _energy(model, energy, speed, apex_height)
        fp = fixed_points(model, E, samples=samples)
    except ValueError as err:
        _fail(err)
    out.mkdir(parents=True, exist_ok=True)
    if not fp.defined:
        typer.echo(f"E = {E:.6g} J: the apex return map is undefined (every sampled step fails)")
    elif not len(fp):
        typer.echo(f"E = {E:.6g} J: no fixed point in the domain")
    for p in fp:
        typer.echo(f"y* = {p.apex_height:.6f} m  vx* = {p.speed:.5f} m/s  λ = {p.multiplier:+.6f} "
                   f"(± {p.multiplier_error:.1e})  {'stable' if p.stable else 'unstable'}")
    ds = xr.Dataset(
        {"next_apex_height": ("apex_height", fp.samples.next_apex_height, {"units": "m"}),
         "status": ("apex_height", fp.samples.status),
         "fixed_point_apex_height": ("fixed_point", np.array([p.apex_height for p in fp]), {"units": "m"}),
         "fixed_point_speed": ("fixed_point", np.array([p.speed for p in fp]), {"units": "m/s"}),
         "multiplier": ("fixed_point", np.array([p.multiplier for p in fp]),
                        {"units": "1", "long_name": "Floquet multiplier λ = P'(y*)"}),
         "stable": ("fixed_point", np.array([int(p.stable) for p in fp], dtype=np.int8))},
        coords={"apex_height": ("apex_height", fp.samples.apex_height, {"units": "m"})},
        attrs={"energy": E, "model": repr(model), "leglab_version": __version__})
    name = "poincare" if plot else "fixed_points"
    save_result(ds, out / f"{name}.nc")
    if plot:
        import matplotlib

        matplotlib.use("Agg")
        from .plot import poincare

        ax = poincare(fp)
        ax.set_title(f"E = {E:.4g} J, α0 = {math.degrees(model.angle_of_attack):.4g}°", fontsize="small")
        ax.figure.tight_layout()
        ax.figure.savefig(out / f"{name}.png", dpi=110)
    typer.echo(f"wrote {out / (name + '.nc')}")


@app.command("gait")
def gait_command(
    apex_height: Annotated[float, typer.Option(help="Guess: apex height [m].")] = 0.147,
    speed: Annotated[float, typer.Option(help="Guess: apex speed [m/s].")] = 1.58,
    period: Annotated[int, typer.Option(help="Steps per period.")] = 1,
    damping: Annotated[Optional[float], typer.Option(help="Leg damping d [N·s/m] (default none).")] = None,
    leg: Leg = "pantograph", rest_length: RestLength = 0.16, stiffness: Stiffness = None,
    k10: K10Default500 = None, spring_stiffness: Spring = None, nu2: Nu2 = 0.5, d14: D14 = 0.1,
    preload: Preload = None, mass: Mass = 0.5, alpha_deg: AlphaDeg = 65.0,
    touchdown_length: Ltd = None, liftoff_length: Llo = None, out: Out = Path("out"),
):
    """A periodic gait of any runner (damped legs, pre-compressed landing) near a guess,
    with all its Floquet multipliers (Newton on the full apex state)."""
    import numpy as np
    import xarray as xr

    from ._version import __version__
    from .io import save_result
    from .legs import Damped
    from .stability import find_gait

    model_flags = dict(leg=leg, rest_length=rest_length, stiffness=stiffness, k10=k10,
                       spring_stiffness=spring_stiffness, nu2=nu2, d14=d14, preload=preload,
                       mass=mass, alpha_deg=alpha_deg, touchdown_length=touchdown_length,
                       liftoff_length=liftoff_length)
    try:
        model = _runner_with_defaults(model_flags)
        if damping is not None:
            model = model.replace(leg=Damped(model.leg, damping))
        gait = find_gait(model, apex_height, speed, period=period)
    except ValueError as err:
        _fail(err)
    if not gait.converged:
        _no_gait(gait)
    else:
        mult = ", ".join(f"{m.real:+.6f}{m.imag:+.6f}j" + (" (trivial)" if t else "")
                         for m, t in zip(gait.multipliers, gait.trivial))
        typer.echo(f"period-{gait.period} gait: y* = {gait.apex_height:.6f} m  vx* = "
                   f"{gait.speed:.5f} m/s  multipliers {mult}  "
                   f"{'stable' if gait.stable else 'unstable'}")
    out.mkdir(parents=True, exist_ok=True)
    ds = xr.Dataset(
        {"multiplier_real": ("multiplier", gait.multipliers.real, {"units": "1", "long_name": "Floquet multiplier, real part"}),
         "multiplier_imag": ("multiplier", gait.multipliers.imag, {"units": "1", "long_name": "Floquet multiplier, imaginary part"}),
         "trivial": ("multiplier", gait.trivial.astype(np.int8))},
        attrs={"apex_height": gait.apex_height, "speed": gait.speed, "period": gait.period,
               "status": gait.status, "stable": int(gait.stable), "residual": gait.residual,
               "iterations": gait.iterations, "model": repr(model), "leglab_version": __version__})
    save_result(ds, out / "gait.nc")
    typer.echo(f"wrote {out / 'gait.nc'}")


def _no_gait(gait):
    """Say that Newton found no gait from the guess (a passive runner's or a hopper's)."""
    typer.echo(f"no gait from this guess ({gait.status} after {gait.iterations} iterations, "
               f"residual {gait.residual:.2g})")


#: the shared model flags of the gait and robustness commands (besides --leg and --damping)
_MODEL_FLAGS = ("rest_length", "stiffness", "k10", "spring_stiffness", "nu2", "d14", "preload",
                "mass", "alpha_deg", "touchdown_length", "liftoff_length")


def _flags(scope: dict) -> dict:
    """The model flags among a command's arguments (pass it ``locals()``)."""
    return {name: scope[name] for name in _MODEL_FLAGS}


def _save_result(ds, out: Path, name: str, draw):
    """Save a result as ``out/<name>.nc`` and its figure, ``draw(ds)``'s axes, as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .io import save_result

    out.mkdir(parents=True, exist_ok=True)
    save_result(ds, out / f"{name}.nc")
    fig = draw(ds).figure
    fig.tight_layout()
    fig.savefig(out / f"{name}.png", dpi=110)
    plt.close(fig)
    typer.echo(f"wrote {out / (name + '.nc')} and {out / (name + '.png')}")


def _gait_runner(leg, damping, model_flags):
    """The runner of ``continue`` and ``boundary``: the Seyfarth et al. (2002) SLIP unless
    flags say otherwise, with an optional damper."""
    from .legs import Damped

    flags = dict(model_flags, leg=leg)
    if leg == "telescopic":
        flags["rest_length"] = flags["rest_length"] or 1.0
        if flags["stiffness"] is None and flags["k10"] is None:
            flags["stiffness"] = 20e3
    model = _runner(**flags)
    return model.replace(leg=Damped(model.leg, damping)) if damping is not None else model


def _parameter_flag(text: str, flag: str):
    """``angle_of_attack_deg`` → ("angle_of_attack", degrees?)."""
    name = text.strip()
    if name.endswith("_deg"):
        return name[:-4], True
    from .experiments import _ANGLES

    if name in _ANGLES:
        raise ValueError(f"{flag} {name}: angles at the command line are in degrees; write {name}_deg")
    return name, False


def _start_gait(model, apex_height, speed, energy):
    """The gait to continue: a conservative runner's stable gait at the energy (else any),
    or Newton from (apex_height, speed)."""
    from .stability import find_gait, fixed_points

    if model.conservative:
        E = _energy(model, energy, speed, apex_height)
        fp = fixed_points(model, E)
        pick = (fp.stable or tuple(fp))[:1]
        if not pick:
            raise ValueError(f"no gait at E = {E:.6g} J for this runner (fixed_points found none)")
        return find_gait(model, pick[0].apex_height, pick[0].speed)
    if speed is None:
        raise ValueError("a non-conservative runner needs --speed and --apex-height: a guess")
    return find_gait(model, apex_height if apex_height is not None else model.leg.rest_length, speed)


@app.command("continue")
def continue_command(
    experiment: Annotated[Optional[Path], typer.Argument(help="Experiment TOML file with [[branches]] (instead of flags).")] = None,
    parameter: Annotated[str, typer.Option(help="Parameter to continue in (angles as *_deg).")] = "angle_of_attack_deg",
    stop: Annotated[float, typer.Option(help="Value to continue to (degrees for *_deg).")] = 75.0,
    speed: Annotated[Optional[float], typer.Option(help="Start apex speed [m/s]: the energy, or the gait guess.")] = 5.0,
    apex_height: Annotated[Optional[float], typer.Option(help="Start apex height [m] (default L0).")] = None,
    energy: Annotated[Optional[float], typer.Option(help="System energy [J] (conservative runners; instead of --speed).")] = None,
    max_points: Annotated[int, typer.Option(help="Points per branch.")] = 200,
    damping: Annotated[Optional[float], typer.Option(help="Leg damping d [N·s/m] (default none).")] = None,
    leg: Leg = "telescopic", rest_length: RestLength = None, stiffness: Stiffness = None,
    k10: K10 = None, spring_stiffness: Spring = None, nu2: Nu2 = None, d14: D14 = None,
    preload: Preload = None, mass: Mass = 80.0, alpha_deg: AlphaDeg = 68.0,
    touchdown_length: Ltd = None, liftoff_length: Llo = None, out: Out = Path("out"),
):
    """Follow a gait along one parameter (pseudo-arclength continuation), locate its folds
    and period doublings, and draw its bifurcation diagram.

    Without flags: the Seyfarth et al. (2002) SLIP (20 kN/m, 80 kg, α0 = 68°) at the energy
    of 5 m/s at y0 = L0, continued in α0 to 75°.
    """
    if experiment is not None:
        return _run_file(experiment, out)
    model_flags = _flags(locals())
    try:
        model = _gait_runner(leg, damping, model_flags)
        name, degrees = _parameter_flag(parameter, "--parameter")
        if degrees:
            from .experiments import to_si

            stop = to_si({parameter: stop}, "--stop", {parameter: "--stop"})[name]
        gait = _start_gait(model, apex_height, speed if energy is None else None, energy)
        if not gait.converged:
            raise ValueError(f"no gait from the start state ({gait.status})")
        from .stability import continue_gait

        t0 = time.perf_counter()
        branch = continue_gait(gait, model, name, stop, max_points=max_points)
    except ValueError as err:
        _fail(err)
    seconds = time.perf_counter() - t0
    for b in branch.bifurcations:
        value = f"{math.degrees(b.value):.6f}°" if name == "angle_of_attack" else f"{b.value:.6g}"
        typer.echo(f"{b.kind.replace('_', ' ')} at {name} = {value}: y* = {b.gait.apex_height:.6f} m, "
                   f"vx* = {b.gait.speed:.5f} m/s")
    if not branch.bifurcations:
        typer.echo("no bifurcation on the branch")
    typer.echo(f"{len(branch)} points in {seconds:.2f} s ({branch.points.attrs['ends']})")
    from .plot import bifurcation_diagram

    _save_result(branch.points, out, "branch", bifurcation_diagram)


@app.command("boundary")
def boundary_command(
    experiment: Annotated[Optional[Path], typer.Argument(help="Experiment TOML file with [[boundaries]] (instead of flags).")] = None,
    sweep: Annotated[Optional[list[str]], typer.Option(help="Range 'name=low:high' (degrees as *_deg); twice.")] = None,
    speed: Annotated[Optional[float], typer.Option(help="Start apex speed [m/s]: the energy, or the gait guess.")] = 5.0,
    apex_height: Annotated[Optional[float], typer.Option(help="Start apex height [m] (default L0).")] = None,
    energy: Annotated[Optional[float], typer.Option(help="System energy [J] (conservative runners).")] = None,
    damping: Annotated[Optional[float], typer.Option(help="Leg damping d [N·s/m] (default none).")] = None,
    leg: Leg = "telescopic", rest_length: RestLength = None, stiffness: Stiffness = None,
    k10: K10 = None, spring_stiffness: Spring = None, nu2: Nu2 = None, d14: D14 = None,
    preload: Preload = None, mass: Mass = 80.0, alpha_deg: AlphaDeg = 68.0,
    touchdown_length: Ltd = None, liftoff_length: Llo = None, out: Out = Path("out"),
):
    """Trace the fold and period-doubling curves of a two-parameter plane (two-parameter
    continuation) and draw them.

    Without flags: the Seyfarth et al. (2002) α0 × k plane (50-80°, 5-50 kN/m) at the
    energy of 5 m/s at y0 = L0.
    """
    if experiment is not None:
        return _run_file(experiment, out)
    model_flags = _flags(locals())
    import numpy as np

    try:
        from .experiments import to_si
        from .stability import stability_boundary

        axes = {}
        for text in sweep or ["angle_of_attack_deg=50:80", "stiffness=5000:50000"]:
            try:
                key, rng = text.split("=", 1)
                lo, hi = (float(v) for v in rng.split(":"))
            except ValueError:
                raise ValueError(f"--sweep must look like 'angle_of_attack_deg=50:80'; got {text!r}") from None
            axes[key.strip()] = [lo, hi]
        axes = {k: tuple(np.atleast_1d(v)) for k, v in to_si(
            {k: np.asarray(v) for k, v in axes.items()}, "--sweep").items()}
        model = _gait_runner(leg, damping, model_flags)
        t0 = time.perf_counter()
        ds = stability_boundary(model, axes, apex_height=apex_height,
                                speed=speed if energy is None else None, energy=energy)
    except ValueError as err:
        _fail(err)
    typer.echo(f"{ds.sizes['curve']} curves ({', '.join(map(str, ds.kind.values))}) in "
               f"{time.perf_counter() - t0:.2f} s")
    def draw(ds):
        import matplotlib.pyplot as plt

        from .plot import boundary_overlay
        from .plot.maps import _DISPLAY

        _, ax = plt.subplots(figsize=(5, 4))
        boundary_overlay(ds, ax)
        ax.set_xlabel(_DISPLAY.get(ds.attrs["x"], (ds.attrs["x"],))[0])
        ax.set_ylabel(_DISPLAY.get(ds.attrs["y"], (ds.attrs["y"],))[0])
        return ax

    _save_result(ds, out, "boundary", draw)


def _run_file(experiment, out):
    from .experiments import load_experiment, run_experiment

    try:
        exp = load_experiment(experiment)
        typer.echo(f"{exp.title} — {exp.figure}")
        run_experiment(exp, out, echo=typer.echo)
    except ValueError as err:
        _fail(err)


def _range(text: str, flag: str):
    """``low:high:num`` → values."""
    import numpy as np

    try:
        lo, hi, num = text.split(":")
        return np.linspace(float(lo), float(hi), int(num))
    except ValueError:
        raise ValueError(f"{flag} must look like 'low:high:num'; got {text!r}") from None


@app.command("basin")
def basin_command(
    apex_heights: Annotated[str, typer.Option(help="Start apex heights 'low:high:num' [m].")] = "0.92:1.5:100",
    speeds: Annotated[str, typer.Option(help="Start apex speeds 'low:high:num' [m/s].")] = "3.5:7:100",
    max_steps: Annotated[int, typer.Option(help="Steps from each start.")] = 50,
    retraction_deg: Annotated[Optional[float], typer.Option("--retraction-deg", help="Swing-leg retraction speed [deg/s].")] = None,
    damping: Annotated[Optional[float], typer.Option(help="Leg damping d [N·s/m] (default none).")] = None,
    leg: Leg = "telescopic", rest_length: RestLength = None, stiffness: Stiffness = None,
    k10: K10 = None, spring_stiffness: Spring = None, nu2: Nu2 = None, d14: D14 = None,
    preload: Preload = None, mass: Mass = 80.0, alpha_deg: AlphaDeg = 68.0,
    touchdown_length: Ltd = None, liftoff_length: Llo = None, out: Out = Path("out"),
    scheduler: Scheduler = None,
):
    """Basin of attraction: where each start apex of a grid leads (a fall, or a gait, and
    after how many steps).  Without flags: the Seyfarth et al. (2002) SLIP at α0 = 68°."""

    from .experiments import to_si
    from .robustness import basin
    from .sweep.backends import connected

    model_flags = _flags(locals())
    try:
        model = _gait_runner(leg, damping, model_flags)
        if retraction_deg is not None:
            model = model.replace(**to_si({"retraction_speed_deg": retraction_deg}, "basin",
                                          {"retraction_speed_deg": "--retraction-deg"}))
        ys, vs = _range(apex_heights, "--apex-heights"), _range(speeds, "--speeds")
        t0 = time.perf_counter()
        with connected(scheduler) as client:
            ds = basin(model, ys, vs, max_steps=max_steps, client=client)
    except ValueError as err:
        _fail(err)
    counts = {name: int((ds.outcome == code).sum()) for code, name in
              ((0, "fell"), (1, "period-1 gait"), (2, "period-2 gait"), (3, "not settled"))}
    typer.echo(f"{ds.outcome.size} starts: " + ", ".join(f"{v} {k}" for k, v in counts.items())
               + f" ({time.perf_counter() - t0:.2f} s)")
    from .plot import basin_map

    _save_result(ds, out, "basin", basin_map)


@app.command("rough-ground")
def rough_ground_command(
    sigma: Annotated[float, typer.Option(help="Ground heights' standard deviation [m].")] = 0.01,
    trials: Annotated[int, typer.Option(help="Runs.")] = 1000,
    max_steps: Annotated[int, typer.Option(help="Step cap of each run.")] = 100,
    seed: Annotated[int, typer.Option(help="The terrain's seed.")] = 0,
    speed: Annotated[Optional[float], typer.Option(help="Start apex speed [m/s] (with --apex-height).")] = 5.0,
    apex_height: Annotated[Optional[float], typer.Option(help="Start apex height [m] (default: the runner's gait at this energy).")] = None,
    damping: Annotated[Optional[float], typer.Option(help="Leg damping d [N·s/m] (default none).")] = None,
    leg: Leg = "telescopic", rest_length: RestLength = None, stiffness: Stiffness = None,
    k10: K10 = None, spring_stiffness: Spring = None, nu2: Nu2 = None, d14: D14 = None,
    preload: Preload = None, mass: Mass = 80.0, alpha_deg: AlphaDeg = 68.0,
    touchdown_length: Ltd = None, liftoff_length: Llo = None, out: Out = Path("out"),
):
    """Runs over random ground (a new height under each touchdown): the steps before a
    fall and the mean first-passage time.  Without --apex-height the runs start on the
    runner's gait at the energy of --speed at y0 = L0."""

    from .robustness import rough_ground

    model_flags = _flags(locals())
    try:
        model = _gait_runner(leg, damping, model_flags)
        if apex_height is None:
            gait = _start_gait(model, None, speed, None)
            if not gait.converged:
                raise ValueError("no gait to start from; give --apex-height and --speed")
            start = gait
        else:
            start = (apex_height, speed)
        t0 = time.perf_counter()
        runs = rough_ground(model, start, sigma=sigma, trials=trials, max_steps=max_steps, seed=seed)
    except ValueError as err:
        _fail(err)
    a = runs.attrs
    typer.echo(f"{trials} runs, σ = {sigma:g} m: {100 * a['fall_fraction']:.1f} % fell within "
               f"{max_steps} steps; mean first-passage time {a['mfpt']:.4g} steps "
               f"(95 %: {a['mfpt_low']:.4g}–{a['mfpt_high']:.4g}); {time.perf_counter() - t0:.2f} s")
    from .plot import first_passage

    _save_result(runs, out, "rough_ground", first_passage)


@app.command("animate")
def animate_command(
    path: Annotated[Path, typer.Argument(help="Output file: .gif or .mp4.")] = Path("out/run.gif"),
    steps: Annotated[int, typer.Option(help="Steps to simulate.")] = 3,
    speed: Annotated[float, typer.Option(help="Start apex speed [m/s].")] = 5.0,
    apex_height: Annotated[Optional[float], typer.Option(help="Start apex height [m] (default L0).")] = None,
    playback: Annotated[float, typer.Option(help="Playback speed (1: real time, 0.25: four times slower).")] = 1.0,
    fps: Annotated[float, typer.Option(help="Frames per second.")] = 30.0,
    hopper: Annotated[bool, typer.Option("--hopper", help="The seed's controlled hopper instead of a passive runner.")] = False,
    damping: Annotated[Optional[float], typer.Option(help="Leg damping d [N·s/m] (default none).")] = None,
    leg: Leg = "telescopic", rest_length: RestLength = None, stiffness: Stiffness = None,
    k10: K10 = None, spring_stiffness: Spring = None, nu2: Nu2 = None, d14: D14 = None,
    preload: Preload = None, mass: Mass = 80.0, alpha_deg: AlphaDeg = 68.0,
    touchdown_length: Ltd = None, liftoff_length: Llo = None,
):
    """Animate a runner (GIF or MP4, by suffix): the body, the leg with its geometry, the
    ground and the ground-reaction force.  Without flags: the Seyfarth et al. (2002) SLIP."""
    from .animation import animate

    try:
        if hopper:
            from .control import studies
            from .control.hopper import run

            source = run(studies.closest_seed_hopper(), *studies.START, steps=steps)
        else:
            from .trajectory import simulate

            model = _gait_runner(leg, damping, _flags(locals()))
            y0 = model.leg.rest_length if apex_height is None else apex_height
            source = simulate(model, y0, speed, steps=steps)
        anim = animate(source, path, fps=fps, speed=playback)
    except ValueError as err:
        _fail(err)
    typer.echo(f"{len(anim.leglab_frames['time'])} frames, {anim.leglab_frames['duration']:.2f} s: "
               f"wrote {path}")


@app.command("reproduce")
def reproduce_command(
    name: Annotated[Optional[str], typer.Argument(help="Built-in experiment (see --list).")] = None,
    full: Annotated[bool, typer.Option("--full", help="Published resolution (slow) instead of coarse.")] = False,
    list_: Annotated[bool, typer.Option("--list", help="List the built-in experiments.")] = False,
    report: Annotated[bool, typer.Option("--report", help="Also write an HTML report (out/index.html).")] = False,
    out: Out = Path("out"), scheduler: Scheduler = None,
):
    """Run a built-in experiment that reproduces a published figure."""
    from .experiments import list_experiments, load_experiment, run_experiment
    from .sweep.backends import connected

    if list_ or name is None:
        for n in list_experiments():
            exp = load_experiment(n)
            typer.echo(f"{n:16s} {exp.figure}: {exp.title}")
        return
    try:
        exp = load_experiment(name)
        with connected(scheduler) as client:
            typer.echo(f"{exp.title} — {exp.figure}")
            started = time.perf_counter()
            summaries = run_experiment(exp, out, scale=1.0 if full else 0.3, demo=not full,
                                       echo=typer.echo, client=client)
    except ValueError as err:
        _fail(err)
    if report:
        from .report import experiment_section, write_report

        page = write_report(out, [experiment_section(exp, summaries, out, time.perf_counter() - started,
                                                     1.0 if full else 0.3)], title=exp.title)
        typer.echo(f"report: {page.resolve()}")


@app.command("demo")
def demo_command(out: Out = Path("out")):
    """The main job on built-in defaults: coarse versions of every built-in experiment
    (about 30 s on two cores once the engine is compiled; on an empty cache it first
    compiles the engine on every core, about a minute more), figures, NetCDF, animations
    and an HTML report (``out/index.html``) in the output folder."""
    import matplotlib
    import numpy as np

    matplotlib.use("Agg")
    from .experiments import _format_summary, list_experiments, load_experiment, run_experiment
    from ._version import __version__
    from .report import Section, animations, experiment_section, write_report

    t0 = time.perf_counter()
    from .warmup import cache_is_cold, compile_engine

    if cache_is_cold():  # a fresh installation: compile on every core first, not on one
        jobs = os.cpu_count() or 1
        typer.echo(f"Compiling the engine on {jobs} processes (first run only; cached afterwards)")
        compile_engine(jobs=jobs, echo=typer.echo)
        typer.echo(f"compiled in {time.perf_counter() - t0:.0f} s")
    lines, sections = [], []
    for name in list_experiments():
        exp = load_experiment(name)
        typer.echo(f"\n{exp.title} — {exp.figure}")
        lines.append(f"## {exp.title}\n{exp.figure}\n")
        started = time.perf_counter()
        summaries = run_experiment(exp, out, scale=0.3, demo=True, echo=typer.echo)
        lines += [f"- {_format_summary(s)}" for s in summaries]
        if exp.published.get("min_speed"):
            pub = ", ".join(f"preload {float(k):.0%}: {v} m/s" for k, v in exp.published["min_speed"].items())
            typer.echo(f"  published minimal stable speeds: {pub}")
            lines.append(f"- published minimal stable speeds: {pub}")
        lines.append("")
        sections.append(experiment_section(exp, summaries, Path(out), time.perf_counter() - started, 0.3))
    from .design import compare_designs
    from .io import save_result
    from .plot import design_comparison

    typer.echo("\nLeg designs at the Cheetah's scale (docs/designs.md)")
    started = time.perf_counter()
    ds = compare_designs(_cheetah_designs(), [0.5, 1.0, 1.5, 2.0], alpha_deg=np.linspace(40, 89.5, 25),
                         k10=np.linspace(50, 2000, 25), robustness=True)
    Path(out).mkdir(parents=True, exist_ok=True)
    save_result(ds, Path(out) / "design_comparison.nc")
    design_comparison(ds).savefig(Path(out) / "design_comparison.png", dpi=110)
    lines.append("## Leg designs at the Cheetah's scale\n")
    rows = []
    for name in ds["design"].values:
        d = ds.sel(design=name)
        line = (f"- {name}: stable area {100 * float(d.stable_fraction[-1]):.1f} % at 2 m/s, "
                f"min stable speed {float(d.min_stable_speed):.3g} m/s")
        own = [(float(v), float(e), float(m)) for v, e, m in
               zip(ds.speed.values, d.basin_extent.values, d.mfpt.values) if np.isfinite(e)]
        if own:  # the design's own gait (α0 65°, k10% 500 N/m): how robust is it
            line += "; its own gait: " + ", ".join(
                f"at {v:g} m/s basin {1e3 * e:.1f} mm, MFPT {m:.3g} steps (σ 1 % L0)"
                for v, e, m in own)
        typer.echo(line[2:])
        lines.append(line)
        rows.append({"map": str(name), "text": line[2:], "seconds": 0.0})
    sections.append(Section("Leg designs at the Cheetah's scale", "docs/designs.md",
                            "Stable area of the α0 × k10% plane per design and speed; basin extent "
                            "and mean first-passage time of each design's own gait.", rows, [],
                            ["design_comparison.png"], ["design_comparison.nc"], [],
                            {"leglab": __version__},
                            time.perf_counter() - started))
    (Path(out) / "summary.md").write_text("# leglab demo\n\n" + "\n".join(lines) + "\n")
    typer.echo("\nAnimations of one gait per leg design")
    anims = animations(Path(out))
    page = write_report(Path(out), sections, anims)
    typer.echo(f"\ndone in {time.perf_counter() - t0:.0f} s; figures, NetCDF and summary.md in {out}/")
    typer.echo(f"report: {page.resolve()}")


def _cheetah_designs():
    """The design-comparison set at the Cheetah's scale (k10% is swept)."""
    from .legs import Pantograph, Telescopic, TwoSegment
    from .runner import SpringMass

    L0, m, a = 0.16, 0.5, math.radians(65)
    designs = {"telescopic (SLIP)": SpringMass(Telescopic(L0, 500.0), m, a),
               "two-segment, knee 170°": SpringMass(TwoSegment.from_rest_length(L0, math.radians(170), k10=500.0), m, a),
               "two-segment, knee 150°": SpringMass(TwoSegment.from_rest_length(L0, math.radians(150), k10=500.0), m, a),
               "telescopic, retraction 3 rad/s": SpringMass(Telescopic(L0, 500.0), m, a, retraction_speed=3.0)}
    for nu2, d14 in [(0.5, 0.1), (0.2, 0.1), (0.3, 0.2), (0.2, 0.4)]:
        designs[f"pantograph ν2 {nu2}, d14 {d14}"] = SpringMass(
            Pantograph.from_k10(500.0, rest_length=L0, nu2=nu2, d14=d14), m, a)
    for p in (0.02, 0.10):
        designs[f"pantograph ν2 0.5, d14 0.1, preload {p:.0%}"] = SpringMass(
            Pantograph.from_k10(500.0, rest_length=L0, nu2=0.5, d14=0.1, preload=p), m, a)
    return designs


@app.command("compile")
def compile_command(
    jobs: Annotated[Optional[int], typer.Option(help="Processes at a time (default: one per core).")] = None,
    task: Annotated[Optional[list[str]], typer.Option(help="A kernel family to compile (repeatable; default: all).")] = None,
    if_cold: Annotated[bool, typer.Option("--if-cold", help="Only if this version's cache is empty (as make test does).")] = False,
):
    """Compile the engine's kernels into the on-disk cache, in parallel processes: a fresh
    installation's first runs then start at once (numba alone compiles on one core)."""
    from .warmup import TASKS, cache_is_cold, compile_engine

    if jobs is not None and jobs < 1:
        _fail(ValueError(f"--jobs must be >= 1, got {jobs}"))
    if task:
        unknown = [t for t in task if t not in TASKS]
        if unknown:
            _fail(ValueError(f"--task: unknown {', '.join(map(repr, unknown))}; valid: "
                             f"{', '.join(map(repr, TASKS))}"))
    if if_cold and not cache_is_cold():
        typer.echo("the engine's cache is warm: nothing to compile")
        return
    t0 = time.perf_counter()
    compile_engine(task or None, jobs=jobs, echo=typer.echo)
    typer.echo(f"done in {time.perf_counter() - t0:.0f} s")


@app.command("compare-designs")
def compare_designs_command(
    speeds: Annotated[str, typer.Option(help="Speeds 'start:stop:num' [m/s].")] = "0.5:2.0:7",
    method: Annotated[str, typer.Option(help="steps_to_fall or apex_map.")] = "steps_to_fall",
    out: Out = Path("out"),
):
    """Compare leg designs at the Cheetah's scale: stable area of the α0 × k10% plane
    and minimal stable speed for telescopic, two-segment, pantograph, preloaded and
    retracting legs."""
    import numpy as np

    from .design import compare_designs
    from .io import save_result

    try:
        start, stop, num = speeds.split(":")
        grid = np.linspace(float(start), float(stop), int(num))
        t0 = time.perf_counter()
        ds = compare_designs(_cheetah_designs(), grid, method=method)
    except ValueError as err:
        _fail(err)
    out.mkdir(parents=True, exist_ok=True)
    save_result(ds, out / "design_comparison.nc")
    import matplotlib

    matplotlib.use("Agg")
    from .plot import design_comparison

    design_comparison(ds).savefig(out / "design_comparison.png", dpi=110)
    for name in ds["design"].values:
        d = ds.sel(design=name)
        typer.echo(f"{name:42s} stable area at {grid[-1]:g} m/s: {100 * float(d.stable_fraction[-1]):5.1f} %, "
                   f"min stable speed {float(d.min_stable_speed):.3g} m/s")
    typer.echo(f"{time.perf_counter() - t0:.1f} s; wrote {out / 'design_comparison.nc'}")


@app.command("design-search")
def design_search_command(
    speed: Annotated[float, typer.Option(help="Start apex speed [m/s] (Cheetah Froude 1: 1.25).")] = 1.25,
    resolution: Annotated[int, typer.Option(help="Points per axis of the α0 × k10% plane.")] = 30,
    out: Out = Path("out"), scheduler: Scheduler = None,
):
    """Search pantograph (ν2, d14, preload) and two-segment (knee rest angle) designs
    for the largest stable region at the Cheetah's scale (L0 0.16 m, m 0.5 kg)."""
    import numpy as np

    from .design import search_pantograph, search_two_segment
    from .io import save_result
    from .sweep.backends import connected

    t0 = time.perf_counter()
    plane = {"alpha_deg": np.linspace(40, 89.5, resolution), "k10": np.linspace(50, 2000, resolution)}
    try:
        with connected(scheduler) as client:
            panto = search_pantograph(np.round(np.arange(0.1, 0.71, 0.1), 2),
                                      np.round(np.arange(0.05, 0.46, 0.05), 2), [0.0, 0.02, 0.05],
                                      speed=speed, client=client, **plane)
            knee = search_two_segment(np.arange(130, 179, 6), speed=speed, client=client, **plane)
    except ValueError as err:
        _fail(err)
    out.mkdir(parents=True, exist_ok=True)
    save_result(panto, out / "design_search_pantograph.nc")
    save_result(knee, out / "design_search_two_segment.nc")
    import matplotlib

    matplotlib.use("Agg")
    from .plot import design_objective

    design_objective(panto, knee).savefig(out / "design_search.png", dpi=110)
    a = panto.attrs
    typer.echo(f"best pantograph: ν2 {a['best_nu2']:g}, d14 {a['best_d14']:g}, preload {100 * a['best_preload']:g} %: "
               f"{100 * a['best_stable_fraction']:.1f} % of the α0 × k10% plane stable at {speed:g} m/s")
    typer.echo(f"best two-segment: knee rest angle {knee.attrs['best_rest_angle_deg']:g}°: "
               f"{100 * knee.attrs['best_stable_fraction']:.1f} %")
    typer.echo(f"{time.perf_counter() - t0:.0f} s; wrote {out / 'design_search.png'}")


quadruped_app = typer.Typer(help="The bounding quadruped: a pitching body on two compliant leg pairs "
                            "(docs/quadruped.md).  Options go before the command: leglab quadruped "
                            "--preset cheetah gait.", no_args_is_help=True)
app.add_typer(quadruped_app, name="quadruped")


@quadruped_app.callback()
def quadruped_options(
    ctx: typer.Context,
    preset: Annotated[str, typer.Option(help="scout (Scout II, Poulakakis et al. 2006) or cheetah (the seed's robot).")] = "scout",
    angle_deg: Annotated[Optional[float], typer.Option("--angle-deg", help="Both legs' touchdown angle from the ground [deg] (default: the preset's).")] = None,
    inertia: Annotated[Optional[float], typer.Option("--inertia", help="Dimensionless pitch inertia J = I/(m d_f d_h) (default: the preset's).")] = None,
):
    """Choose the quadruped the commands below run on."""
    import leglab

    from .experiments import to_si

    if preset not in ("scout", "cheetah"):
        _fail(ValueError(f"--preset must be scout or cheetah; got {preset!r}"))
    changes = {}
    try:
        if angle_deg is not None:
            changes |= {"angle": to_si({"angle_of_attack_deg": angle_deg}, "quadruped",
                                       {"angle_of_attack_deg": "--angle-deg"})["angle_of_attack"]}
        if inertia is not None:
            changes["dimensionless_inertia"] = inertia
        base = leglab.scout_quadruped() if preset == "scout" else leglab.cheetah_quadruped()
        ctx.obj = base.replace(**changes) if changes else base
    except ValueError as err:
        _fail(err)


#: where the presets' gaits start Newton (their bound, and the Cheetah's pronk)
_QUADRUPED_GUESS = {"scout": (0.366, 1.097, 0.0, -3.65), "cheetah": (0.1473, 1.581, 0.0, 0.0)}


_GuessHeight = Annotated[Optional[float], typer.Option("--apex-height", help="Guess: apex height [m] (default: the preset's gait).")]
_GuessSpeed = Annotated[Optional[float], typer.Option("--speed", help="Guess: apex speed [m/s].")]
_GuessPitch = Annotated[Optional[float], typer.Option("--pitch-deg", help="Guess: pitch at the apex [deg].")]
_GuessRate = Annotated[Optional[float], typer.Option("--pitch-rate-deg", help="Guess: pitch rate at the apex [deg/s].")]
_Period = Annotated[int, typer.Option(help="Apexes per period.")]


@quadruped_app.command("gait")
def quadruped_gait(
    ctx: typer.Context,
    apex_height: _GuessHeight = None, speed: _GuessSpeed = None, pitch_deg: _GuessPitch = None,
    pitch_rate_deg: _GuessRate = None, period: _Period = 1,
    out: Out = Path("out"),
):
    """A periodic gait (bound or pronk) near a guess: its apex, phases and multipliers, saved
    as quadruped_gait.nc."""
    import math

    import numpy as np

    import leglab

    q = ctx.obj
    g = _quadruped_gait(q, apex_height, speed, pitch_deg, pitch_rate_deg, period)
    s = g.state
    typer.echo(f"gait: apex {s['apex_height']:.6f} m, pitch {math.degrees(s['pitch']):.4f}°, speed "
               f"{s['speed']:.6f} m/s, pitch rate {math.degrees(s['pitch_rate']):.3f}°/s; period {g.period}")
    typer.echo(f"phases: {g.contact_sequence}")
    mu = ", ".join(f"{m.real:.5g}{m.imag:+.3g}j" if abs(m.imag) > 1e-12 else f"{m.real:.5g}"
                   for m in g.multipliers)
    typer.echo(f"multipliers: {mu} ({'stable' if g.stable else 'unstable'}; "
               f"|μ|max {g.spectral_radius:.4f} besides the trivial 1)")
    import xarray as xr

    from .io import save_result

    ds = xr.Dataset({"state": ("coordinate", g.coordinates),
                     "multiplier_real": ("multiplier", g.multipliers.real),
                     "multiplier_imag": ("multiplier", g.multipliers.imag),
                     "trivial": ("multiplier", g.trivial.astype(np.int8))},
                    coords={"coordinate": [c.name for c in q.section]},
                    attrs={"contact_sequence": g.contact_sequence, "period": g.period,
                           "stable": int(g.stable), "residual": g.residual, "model": repr(q)})
    out.mkdir(parents=True, exist_ok=True)
    save_result(ds, out / "quadruped_gait.nc")
    typer.echo(f"wrote {out / 'quadruped_gait.nc'}")


def _quadruped_gait(q, apex_height, speed, pitch_deg, pitch_rate_deg, period):
    """The gait near a guess (the preset's gait where a coordinate is not given), printed;
    exits with 1 where Newton does not converge."""
    import math

    import leglab

    y, v, th, w = _QUADRUPED_GUESS["scout" if q.mass > 5 else "cheetah"]
    for flag, value in (("--pitch-deg", pitch_deg), ("--pitch-rate-deg", pitch_rate_deg)):
        if value is not None and not math.isfinite(value):
            _fail(ValueError(f"{flag} must be a finite number of degrees; got {value}"))
    y = y if apex_height is None else apex_height
    v = v if speed is None else speed
    th = th if pitch_deg is None else math.radians(pitch_deg)
    w = w if pitch_rate_deg is None else math.radians(pitch_rate_deg)
    try:
        g = leglab.find_gait(q, apex_height=y, speed=v, pitch=th, pitch_rate=w, period=period)
    except ValueError as err:
        _fail(err)
    typer.echo(f"{q!r}")
    if not g.converged:
        typer.echo(f"no gait from this guess ({g.status}, residual {g.residual:.2e})")
        raise typer.Exit(1)
    return g


@quadruped_app.command("continue")
def quadruped_continue(
    ctx: typer.Context,
    parameter: Annotated[str, typer.Argument(help="The parameter to follow: dimensionless_inertia, energy, k10, front_distance, ...; an angle as front_angle_deg, hind_angle_deg or angle_deg (both).")],
    end: Annotated[float, typer.Argument(help="Where to follow it to, in the parameter's units (degrees for *_deg).")],
    apex_height: _GuessHeight = None, speed: _GuessSpeed = None, pitch_deg: _GuessPitch = None,
    pitch_rate_deg: _GuessRate = None, period: _Period = 1,
    out: Out = Path("out"),
):
    """Follow a gait (the preset's, or one near the guess) in one parameter, with its folds,
    period doublings and Neimark-Sacker points: quadruped_branch.nc and .png."""
    import math

    import leglab

    from .plot import bifurcation_diagram

    q = ctx.obj
    name = parameter
    if name.endswith("_deg"):
        name = name[:-4]
        quantity = q.parameters.get(name)
        if quantity is None or quantity.unit != "rad":
            _fail(ValueError(f"{parameter!r}: only angles are given in degrees; {name!r} is not an angle "
                             "parameter of this quadruped"))
        end = math.radians(end)
    elif name in q.parameters and q.parameters[name].unit == "rad":
        _fail(ValueError(f"{parameter!r} is an angle: give it in degrees as {parameter}_deg"))
    g = _quadruped_gait(q, apex_height, speed, pitch_deg, pitch_rate_deg, period)
    try:
        branch = leglab.continue_gait(g, q, name, end)
    except ValueError as err:
        _fail(err)
    p = branch.points
    marks = [f"{label} at {float(v):.6g}" for v, label in zip(p[name].values, p.label.values)
             if label and label not in ("start", "end")]
    typer.echo(f"{p.sizes['point']} points to {float(p[name].values[-1]):.6g} ({branch.attrs.get('end')}); "
               + (", ".join(marks) if marks else "no bifurcation on the way"))
    _save_result(p, out, "quadruped_branch", lambda ds: bifurcation_diagram(ds))


@quadruped_app.command("animate")
def quadruped_animate(
    ctx: typer.Context,
    path: Annotated[Path, typer.Argument(help="Output file: .gif or .mp4.")] = Path("out/quadruped.gif"),
    apex_height: _GuessHeight = None, speed: _GuessSpeed = None, pitch_deg: _GuessPitch = None,
    pitch_rate_deg: _GuessRate = None, period: _Period = 1,
    steps: Annotated[int, typer.Option(help="Apexes to simulate from the gait's.")] = 4,
    playback: Annotated[float, typer.Option(help="Playback speed (1: real time, 0.25: four times slower).")] = 0.25,
    fps: Annotated[float, typer.Option(help="Frames per second.")] = 30.0,
):
    """Animate the quadruped on its gait (the preset's, or one near the guess): the body and
    both legs with their geometry, the time, the section and the phase."""
    import leglab

    from ._validate import check_integer, check_positive

    try:  # (before any work)
        check_positive("--playback", playback, "× real time", scalar=True)
        check_positive("--fps", fps, "frames/s", scalar=True)
        check_integer("--steps", steps, 1)
        if path.suffix.lower() not in (".gif", ".mp4"):
            raise ValueError(f"PATH must end in .gif or .mp4; got {str(path)!r}")
    except ValueError as err:
        _fail(err)
    q = ctx.obj
    g = _quadruped_gait(q, apex_height, speed, pitch_deg, pitch_rate_deg, period)
    x = g.coordinates
    try:
        traj = leglab.simulate(q, x[0], x[2], steps=steps, pitch=x[1], pitch_rate=x[3])
        anim = leglab.animate(traj, path, fps=fps, speed=playback)
    except ValueError as err:
        _fail(err)
    typer.echo(f"{len(anim.leglab_frames['time'])} frames, {anim.leglab_frames['duration']:.2f} s: wrote {path}")


@quadruped_app.command("map")
def quadruped_map(
    ctx: typer.Context,
    angles_deg: Annotated[str, typer.Option("--angles-deg", help="Both axes' touchdown angles [deg], start:stop:num.")] = "65:80:31",
    max_steps: Annotated[int, typer.Option(help="Apexes to run at most.")] = 25,
    method: Annotated[str, typer.Option(help="steps_to_fall (apexes before the fall) or gait (the gait Newton finds at each point, its largest multiplier).")] = "steps_to_fall",
    period: _Period = 1,
    out: Out = Path("out"),
):
    """Apexes to fall (or the gait) over the front and the hind touchdown angles, from the
    preset's gait: quadruped_map.nc and .png."""
    import math

    import numpy as np

    import leglab

    q = ctx.obj
    preset = "scout" if q.mass > 5 else "cheetah"
    try:
        lo, hi, num = (float(x) for x in angles_deg.split(":"))
        if num != int(num) or num < 1:
            raise ValueError(f"--angles-deg num must be a whole number >= 1; got {num:g}")
        angles = np.asarray(to_radians(np.linspace(lo, hi, int(num)), "--angles-deg"))
        if method not in ("steps_to_fall", "gait"):
            raise ValueError(f"--method must be steps_to_fall or gait; got {method!r}")
        y, v, th, w = _QUADRUPED_GUESS[preset]
        ds = leglab.stability_map(q, {"front_angle": angles, "hind_angle": angles}, apex_height=y,
                                  speed=v, start={"pitch": th, "pitch_rate": w}, max_steps=max_steps,
                                  method=method, period=period)
    except ValueError as err:
        _fail(err)

    def draw(ds):
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(5.5, 4.5))
        if method == "gait":
            values, label, cmap = np.log10(ds.spectral_radius.T), "log10 |μ|max (< 0: stable)", "coolwarm"
        else:
            values, label, cmap = ds.steps.T, "apexes before the fall", "viridis"
        mesh = ax.pcolormesh(np.degrees(ds.front_angle), np.degrees(ds.hind_angle), values,
                             shading="nearest", cmap=cmap)
        ax.figure.colorbar(mesh, ax=ax, label=label)
        ax.set_xlabel("front touchdown angle α_f [deg]")
        ax.set_ylabel("hind touchdown angle α_h [deg]")
        return ax

    if method == "gait":
        typer.echo(f"{int((ds.converged == 1).sum())} of {ds.converged.size} points have a gait, "
                   f"{int((ds.stable == 1).sum())} stable")
    else:
        typer.echo(f"{int((ds.steps == max_steps).sum())} of {ds.steps.size} points run {max_steps} apexes")
    _save_result(ds, out, "quadruped_map", draw)


def to_radians(values, flag):
    """Degrees from a flag, checked as every angle flag is (0 to 90), in radians."""
    import numpy as np

    values = np.asarray(values, float)
    if np.any(values <= 0) or np.any(values > 90):
        raise ValueError(f"{flag} must be in (0, 90] degrees; got {values.min():g} to {values.max():g}")
    return np.radians(values)


hopper_app = typer.Typer(help="The controlled hopper (seed chapter 3): studies on the configuration "
                         "closest to the seed's Table 3.3 (or on the Table's values, --seed-table). "
                         "Options go before the study: leglab hopper --stance-motor sweep step-study.",
                         no_args_is_help=True)
app.add_typer(hopper_app, name="hopper")


@hopper_app.callback()
def hopper_options(
    ctx: typer.Context,
    alpha_deg: Annotated[Optional[float], typer.Option("--alpha-deg", help="Desired angle of attack [deg] (default: 74, with --seed-table 70).")] = None,
    k_rot: Annotated[Optional[float], typer.Option(help="Rotational stiffness k_rot [N·m/rad] (default 1).")] = None,
    damper: Annotated[str, typer.Option(help="Damper reading: relative (motor-leg rate) or leg (eq. 3.1.8 as printed).")] = "relative",
    stance_motor: Annotated[str, typer.Option(help="Stance motor: replay, sweep, model or off.")] = "replay",
    swing_fraction: Annotated[Optional[float], typer.Option(help="Swing time / predicted flight time (default 0.6, with --seed-table 0.8).")] = None,
    seed_table: Annotated[bool, typer.Option("--seed-table", help="The seed's Table 3.3 values unchanged (70°, 2.15 % preload).")] = False,
):
    """Choose the hopper the studies below run on."""
    import math

    from .control import studies

    from .experiments import to_si

    changes = {"damper": damper, "stance_motor": stance_motor}
    try:
        if alpha_deg is not None:  # (degrees, checked as every command checks them)
            changes |= to_si({"angle_of_attack_deg": alpha_deg}, "hopper", FLAG_NAMES)
    except ValueError as err:
        _fail(err)
    if k_rot is not None:
        changes["rotational_stiffness"] = k_rot
    if swing_fraction is not None:
        changes["swing_fraction"] = swing_fraction
    try:
        ctx.obj = (studies.seed_hopper if seed_table else studies.closest_seed_hopper)(**changes)
    except ValueError as err:
        _fail(err)


def _save_run(result, out: Path, name: str):
    import matplotlib

    matplotlib.use("Agg")
    from .io import save_result
    from .plot import hopper_overview, hopper_stance_forces, swing_commands

    out.mkdir(parents=True, exist_ok=True)
    save_result(result.steps, out / f"{name}_steps.nc")
    save_result(result.trajectory, out / f"{name}_trajectory.nc")
    hopper_overview(result).savefig(out / f"{name}.png", dpi=110)
    if result.steps.sizes["step"] > 2:
        swing_commands(result, step=1).savefig(out / f"{name}_swing.png", dpi=110)
        hopper_stance_forces(result, step=1).savefig(out / f"{name}_stance_forces.png", dpi=110)


@hopper_app.command("readings")
def hopper_readings(ctx: typer.Context, out: Out = Path("out")):
    """The seed's chapter-3 claims measured under every reading of the stance motor and
    the damper (docs/hopper.md): a table on screen and readings.nc."""
    import math

    from .control import studies
    from .io import save_result

    ds = studies.readings(ctx.obj)
    out.mkdir(parents=True, exist_ok=True)
    save_result(ds, out / "readings.nc")

    def cm(v):
        return "—" if math.isnan(v) else f"{100 * v:+.1f} cm"

    typer.echo("motor   damper    steps  ended              energy held  hip/leg force  step down  step up  "
               "slowest start  sensing error")
    for m in ds.stance_motor.values:
        for d in ds.damper.values:
            r = ds.sel(stance_motor=m, damper=d)
            spread, ratio = float(r.energy_spread), float(r.hip_force_ratio)
            speed, sense = float(r.minimal_speed), float(r.sensing_error)
            typer.echo(f"{m:7s} {d:8s}  {int(r.steps):5d}  {str(r.status.values):17s}  "
                       f"{'—' if math.isnan(spread) else f'{1e3 * spread:.3f} mJ':>11s}  "
                       f"{'—' if math.isnan(ratio) else f'{ratio:.1e}':>13s}  {cm(float(r.step_down)):>9s}  "
                       f"{cm(float(r.step_up)):>7s}  {'—' if math.isnan(speed) else f'{speed:.2f} m/s':>13s}  "
                       f"{'—' if math.isnan(sense) else f'±{100 * sense:.1f} %':>13s}")
    typer.echo(f"wrote {out / 'readings.nc'}")


@hopper_app.command("gait")
def hopper_gait(ctx: typer.Context,
                apex_height: Annotated[float, typer.Option(help="Guess: apex height [m].")] = 0.155,
                speed: Annotated[float, typer.Option(help="Guess: apex speed [m/s].")] = 1.0,
                setpoint: Annotated[Optional[float], typer.Option(help="The PID's energy set point [J] (default: the guess's energy).")] = None,
                period: Annotated[int, typer.Option(help="Steps per period.")] = 1,
                out: Out = Path("out")):
    """A periodic gait of the closed loop near a guess (Newton on everything the next step
    depends on, the replayed stance included) and its largest multipliers: hopper_gait.nc."""
    import dataclasses

    from .control import PID
    from .control.gait import find_hopper_gait
    from .io import save_result

    hopper = ctx.obj
    try:
        if setpoint is not None:
            if not isinstance(hopper.controller, PID):
                raise ValueError("--setpoint needs the PID controller")
            hopper = hopper.replace(controller=dataclasses.replace(hopper.controller, setpoint=setpoint))
        gait = find_hopper_gait(hopper, apex_height, speed, period=period)
    except ValueError as err:
        _fail(err)
    if not gait.converged:
        _no_gait(gait)
    else:
        mult = ", ".join(f"{m.real:+.4f}{m.imag:+.4f}j" for m in gait.multipliers[:6])
        typer.echo(f"period-{gait.period} gait: apex {gait.apex_height:.6f} m, {gait.speed:.5f} m/s, "
                   f"energy {gait.energy:.6f} J; largest multipliers {mult} (|λ|max "
                   f"{gait.spectral_radius:.4f}: {'stable' if gait.stable else 'unstable'})")
    out.mkdir(parents=True, exist_ok=True)
    save_result(gait.to_dataset(), out / "hopper_gait.nc")
    typer.echo(f"wrote {out / 'hopper_gait.nc'}")


@hopper_app.command("map")
def hopper_map_command(
    ctx: typer.Context,
    sweep: Annotated[list[str], typer.Option(help="Axis 'name=start:stop:num' (angle_of_attack_deg, rotational_stiffness, swing_fraction, kp, ...); 1-3 times.")],
    method: Annotated[str, typer.Option(help="steps_to_fall, energy_drift, step_study, largest_step or minimal_speed.")] = "steps_to_fall",
    max_steps: Annotated[int, typer.Option(help="Step cap for steps_to_fall and energy_drift.")] = 50,
    out: Out = Path("out"), scheduler: Scheduler = None,
):
    """A map of the controlled hopper over its own parameters, on the compiled closed loop:
    hopper_map.nc and hopper_map.png."""
    import matplotlib

    from .experiments import to_si
    from .io import save_result
    from .sweep import stability_map
    from .sweep.backends import connected

    t0 = time.perf_counter()
    try:
        axes = to_si(dict(_parse_axis(s) for s in sweep), "--sweep")
        with connected(scheduler) as client:
            ds = stability_map(ctx.obj, axes, method=method, max_steps=max_steps, client=client)
    except ValueError as err:
        _fail(err)
    out.mkdir(parents=True, exist_ok=True)
    save_result(ds, out / "hopper_map.nc")
    matplotlib.use("Agg")
    from .plot import hopper_map

    if len(ds.dims) <= 2:
        ax = hopper_map(ds)
        ax.figure.tight_layout()
        ax.figure.savefig(out / "hopper_map.png", dpi=110)
    main = [v for v in ds.data_vars if v != "status"][0]
    finite = ds[main].where(ds[main] == ds[main])
    typer.echo(f"{method} map of {ds.attrs['swept']}: {ds.sizes} in {time.perf_counter() - t0:.1f} s; "
               f"{main} from {float(finite.min()):.4g} to {float(finite.max()):.4g}")
    typer.echo(f"wrote {out / 'hopper_map.nc'}")


@hopper_app.command("design-search")
def hopper_design_search(
    ctx: typer.Context,
    designs: Annotated[int, typer.Option(help="Designs per round (a Sobol sequence).")] = 64,
    rounds: Annotated[int, typer.Option(help="Rounds; each after the first searches a box half as wide around the best.")] = 2,
    seed: Annotated[int, typer.Option(help="Seed of the sequence.")] = 0,
    out: Out = Path("out"),
):
    """Search α0, L_td, k_rot, d_rot, the swing fraction and the PID's gains for a hopper
    that meets the seed's chapter-3 claims together: hopper_design_search.nc and .png."""
    import math

    import matplotlib

    from . import design
    from .io import save_result

    t0 = time.perf_counter()
    try:
        ds = design.design_search(ctx.obj, designs=designs, rounds=rounds, seed=seed)
    except ValueError as err:
        _fail(err)
    out.mkdir(parents=True, exist_ok=True)
    save_result(ds, out / "hopper_design_search.nc")
    matplotlib.use("Agg")
    from .plot import design_front

    ax = design_front(ds)
    ax.figure.tight_layout()
    ax.figure.savefig(out / "hopper_design_search.png", dpi=110)
    b = ds.isel(design=ds.attrs["best"])
    met = [name for name, _ in design.DESIGN_CLAIMS if int(b[f"meets_{name}"])]
    missed = [name for name, _ in design.DESIGN_CLAIMS if not int(b[f"meets_{name}"])]
    typer.echo(f"{ds.sizes['design']} designs in {time.perf_counter() - t0:.1f} s; best meets "
               f"{int(b.claims_met)} of {len(design.DESIGN_CLAIMS)} claims"
               + (f" (misses {', '.join(missed)})" if missed else "") + ":")
    typer.echo(f"  α0 {math.degrees(float(b.angle_of_attack)):.2f}°, L_td {float(b.touchdown_length):.4f} m, "
               f"k_rot {float(b.rotational_stiffness):.3f} N·m/rad, d_rot {float(b.rotational_damping):.4f} N·m·s/rad, "
               f"swing {float(b.swing_fraction):.3f}, Kp {float(b.kp):.4f}, Ki {float(b.ki):.4f}, Kd {float(b.kd):.4f}")
    typer.echo(f"  energy spread {1e3 * float(b.energy_spread):.4f} mJ, steps {100 * float(b.step_down):+.2f} / "
               f"{100 * float(b.step_up):+.2f} cm, slowest start {float(b.minimal_speed):.2f} m/s, "
               f"±1 % sensing {'ran' if int(b.sensing_error) else 'fell'}; met: {', '.join(met) or 'none'}")
    typer.echo(f"wrote {out / 'hopper_design_search.nc'}")


@hopper_app.command("step-study")
def hopper_step_study(ctx: typer.Context, down: Annotated[float, typer.Option(help="Step down at x = 5 m [m].")] = -0.015,
                      up: Annotated[float, typer.Option(help="Step up at x = 10 m [m].")] = 0.015,
                      out: Out = Path("out")):
    """Seed Table 3.3: a step down at x = 5 m and back up at x = 10 m."""
    from .control import studies

    try:
        result = studies.step_study(ctx.obj, down=down, up=up)
    except ValueError as err:
        _fail(err)
    _save_run(result, out, "step_study")
    s = result.steps
    typer.echo(f"{result.status}: {s.sizes['step']} steps to x = {float(s.apex_x[-1]):.2f} m; apex energy "
               f"{float(s.energy.min()):.4f}-{float(s.energy.max()):.4f} J; wrote {out / 'step_study.png'}")


@hopper_app.command("largest-step")
def hopper_largest_step(ctx: typer.Context, direction: Annotated[str, typer.Argument(help="down or up")] = "down",
                        out: Out = Path("out")):
    """The largest step down or up the hopper survives (bisection) and its recovery."""
    from .control import studies

    try:
        found = studies.largest_step(ctx.obj, direction)
    except ValueError as err:
        _fail(err)
    _save_run(found["run"], out, f"largest_step_{direction}")
    typer.echo(f"largest step {direction}: {100 * found['height']:+.1f} cm; energy recovered after "
               f"{found['recovery_steps']} steps")


@hopper_app.command("min-speed")
def hopper_min_speed(ctx: typer.Context):
    """The slowest start speed from which the hopper keeps running (seed: 0.7 m/s)."""
    from .control import studies

    typer.echo(f"minimal stable speed: {studies.minimal_speed(ctx.obj):.2f} m/s")


@hopper_app.command("disturbance")
def hopper_disturbance(ctx: typer.Context, kick: Annotated[float, typer.Option(help="Change of apex kinetic energy [J].")] = -0.02,
                       out: Out = Path("out")):
    """Recovery from an energy disturbance at one apex."""
    from .control import studies

    try:
        found = studies.disturbance_recovery(ctx.obj, kick=kick)
    except ValueError as err:
        _fail(err)
    _save_run(found["run"], out, "disturbance")
    typer.echo(f"{found['run'].status}; back within 2 % of the set point after {found['recovery_steps']} steps")


@hopper_app.command("sensing")
def hopper_sensing(ctx: typer.Context, error: Annotated[float, typer.Option(help="Relative error of the β potentiometer.")] = 0.03,
                   out: Out = Path("out")):
    """Seed §3.4.2 / Fig. 3.6: leg-force error from a β measurement error, and the speed
    measurement error the controller tolerates in simulation."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from .control import studies

    try:
        beta, err, rel = studies.sensing_error_curve(error=error)
    except ValueError as problem:
        _fail(problem)
    k = int(np.nanargmax(err))
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(beta, err, color="k")
    ax.set_xlabel("β [deg]")
    ax.set_ylabel("e_Fleg [N]")
    fig.tight_layout()
    fig.savefig(out / "sensing_error.png", dpi=110)
    typer.echo(f"leg-force error for {100 * error:+g} % on β: at most {err[k]:.3f} N ({100 * rel[k]:.1f} %) at "
               f"β = {beta[k]:.0f}°")
    tol = studies.tolerated_sensing_error(ctx.obj)
    typer.echo(f"apex-speed measurement error tolerated for 60 steps: ±{100 * tol:.1f} %")



def _finite_numbers(command):
    """``command`` with its number options checked first: a NaN or an infinity (which the
    command line's float type accepts) is refused naming the flag, before a derived quantity
    (an energy from --speed, a stiffness from --k10) could carry it on under another name."""
    import functools

    @functools.wraps(command)
    def checked(*args, **kwargs):
        for name, value in kwargs.items():
            if isinstance(value, float) and not math.isfinite(value):
                _fail(ValueError(f"--{name.replace('_', '-')} must be a finite number; got {value}"))
        return command(*args, **kwargs)

    return checked


for _group in (app, hopper_app):  # (every command, once all are registered)
    for _info in _group.registered_commands:
        _info.callback = _finite_numbers(_info.callback)


if __name__ == "__main__":
    main()
