"""Built-in studies of the controlled hopper (seed §3.4)."""

from __future__ import annotations

import math

import numpy as np

from .._validate import check_interval, check_positive
from ..legs import Pantograph
from .hopper import ControlledHopper, run
from .terrain import Terrain

__all__ = ["seed_hopper", "closest_seed_hopper", "seed_claims", "readings", "seed_gaits", "step_study", "largest_step", "minimal_speed", "disturbance_recovery",
           "sensing_error_curve", "tolerated_sensing_error"]

#: Start apex of the seed's step study (Table 3.3): y0 = 0.155 m, vx0 = 1 m/s.
START = (0.155, 1.0)


def seed_hopper(**changes):
    """The hopper of seed Table 3.3, unchanged: pantograph leg (ν2 0.5, d14 0.1, k10 500 N/m,
    spring preload 2.15 %), α0 70°, k_rot 1 N·m/rad, d_rot 0.01 N·m·s/rad, L_td = 0.96 L0,
    m 0.5 kg, m_leg 0.02 kg; start apex y0 0.155 m, vx0 1 m/s (:data:`START`).  Under no
    reading of the damper or the stance motor does it run more than a few steps in leglab
    (docs/hopper.md); :func:`closest_seed_hopper` is the nearest configuration that does.
    ``changes`` override any field."""
    leg = Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1, preload=0.0215)
    fields = {"leg": leg, "angle_of_attack": math.radians(70.0), "rotational_stiffness": 1.0,
              "rotational_damping": 0.01, "touchdown_length": 0.96 * 0.16} | changes
    return ControlledHopper(**fields)


def closest_seed_hopper(**changes):
    """The configuration closest to seed Table 3.3 that runs steadily in leglab: the
    relative damper, the motor replaying the previous stance, α0 74° (not 70°), the swing
    over 0.6 of the predicted flight time, and no spring preload (with the Table's 2.15 %
    no angle near 74° runs); everything else as :func:`seed_hopper`.  ``changes`` override
    any field."""
    leg = Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1)
    settings = {"leg": leg, "angle_of_attack": math.radians(74.0), "swing_fraction": 0.6,
                "damper": "relative", "stance_motor": "replay"} | changes
    return seed_hopper(**settings)


def step_study(hopper=None, down=-0.015, up=0.015, at=(5.0, 10.0), until_x=15.0, start=START):
    """Seed Table 3.3: a step down at x = 5 m and back up at x = 10 m; returns the run."""
    hopper = closest_seed_hopper() if hopper is None else hopper
    terrain = Terrain.steps(list(at), [down, up])
    return run(hopper.replace(terrain=terrain), *start, steps=10_000, until_x=until_x)


def _recovered(result, at, tolerance=0.02):
    """Steps after ``at`` until the apex energy is back within ``tolerance`` (relative) of
    its value before the step; None if never."""
    s = result.steps
    before = s.energy.values[s.apex_x.values < at]
    after = np.flatnonzero(s.apex_x.values >= at)
    if before.size == 0 or after.size == 0:
        return None
    ref = before[-1]
    ok = np.abs(s.energy.values[after] - ref) <= tolerance * abs(ref)
    return int(np.argmax(ok)) if ok.any() else None


def largest_step(hopper=None, direction="down", *, at=5.0, until_x=10.0, start=START, resolution=1e-3,
                 limit=0.08):
    """The largest single step (m) the hopper survives, by bisection, with the steps it
    needs to recover its energy.  ``direction`` is 'down' or 'up'."""
    if direction not in ("down", "up"):
        raise ValueError(f"direction must be 'down' or 'up'; got {direction!r}")
    hopper = closest_seed_hopper() if hopper is None else hopper
    sign = -1.0 if direction == "down" else 1.0

    def survives(height, trajectory=False):  # (the bisection on the compiled loop)
        terrain = Terrain.steps([at], [sign * height])
        return run(hopper.replace(terrain=terrain), *start, steps=10_000, until_x=until_x,
                   trajectory=trajectory)

    lo, hi = 0.0, min(limit, 0.9 * hopper.touchdown_length)
    if not survives(lo).survived:
        raise ValueError("the hopper does not survive even on flat ground from this start")
    if survives(hi).survived:
        lo = hi
    while hi - lo > resolution and lo < hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if survives(mid).survived else (lo, mid)
    result = survives(lo, trajectory=True)
    return {"height": sign * lo, "recovery_steps": _recovered(result, at), "run": result}


def minimal_speed(hopper=None, speeds=None, *, steps=40, apex_height=START[0]):
    """The slowest start speed (m/s) from which the hopper runs ``steps`` steps, scanning
    ``speeds`` (default 0.3-1.5 m/s in 0.05 m/s)."""
    hopper = closest_seed_hopper() if hopper is None else hopper
    speeds = np.arange(0.3, 1.501, 0.05) if speeds is None else np.asarray(speeds, dtype=float)
    from .hopper import _compiled_controller, run_batch

    if _compiled_controller(hopper.controller):  # all start speeds in one batch on the threads
        ok = run_batch(hopper, apex_height, speeds, steps=steps).final_status.values == 0
    else:
        ok = [run(hopper, apex_height, float(v), steps=steps).survived for v in speeds]
    return float(speeds[int(np.argmax(ok))]) if any(ok) else math.nan


def disturbance_recovery(hopper=None, kick=-0.05, at_step=10, steps=60, start=START):
    """Change the apex kinetic energy by ``kick`` (J) at one apex; returns the run and the
    steps until the energy is back within 2 % of its set point."""
    hopper = closest_seed_hopper() if hopper is None else hopper
    result = run(hopper, *start, steps=steps, energy_kick=(at_step, kick))
    e = result.steps.energy.values
    target = float(hopper.energy(*start))
    ok = np.flatnonzero(np.abs(e[at_step + 1:] - target) <= 0.02 * target)
    return {"run": result, "recovery_steps": int(ok[0]) + 1 if ok.size else None}


def sensing_error_curve(leg=None, error=0.03, beta_deg=None):
    """Seed §3.4.2, Fig. 3.6: leg-force error over the joint angle β when β is measured with
    a relative error (a potentiometer, +3 %): ``|F(β (1 + e)) - F(β)|``.

    Returns ``(beta_deg, force_error [N], relative_error)``.
    """
    leg = Pantograph(0.16, 0.5, 0.1, 4800.0) if leg is None else leg
    check_interval("error", error, -0.5, 0.5)
    beta = np.radians(np.linspace(90, 180, 901) if beta_deg is None else np.asarray(beta_deg, float))
    beta = beta[beta * (1 + error) <= np.pi]

    def force(b):
        j, h, i, c = leg.j, leg.h, leg.i, leg.spring_stiffness
        L = np.sqrt(j * j + h * h - 2 * j * h * np.cos(b))
        d = np.sqrt(i * i + h * h - 2 * i * h * np.cos(b))
        return c * i * L / j * ((i + h) / d - 1)

    f = force(beta)
    err = np.abs(force(beta * (1 + error)) - f)
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = np.where(f > 0, err / f, np.nan)
    return np.degrees(beta), err, rel


def tolerated_sensing_error(hopper=None, steps=60, start=START, resolution=0.0025, limit=0.2, seed=0):
    """The largest relative error of the measured apex speed (uniform, ± each step) with
    which the hopper still runs ``steps`` steps, by bisection (seed: about 1 %)."""
    hopper = closest_seed_hopper() if hopper is None else hopper
    check_positive("resolution", resolution)
    lo, hi = 0.0, limit

    def survives(error):
        return run(hopper, *start, steps=steps, sensing_error=error, seed=seed, trajectory=False).survived

    if survives(hi):
        return hi
    while hi - lo > resolution:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if survives(mid) else (lo, mid)
    return lo


#: The seed's claims for its hopper (chapter 3), which :func:`seed_claims` measures.
SEED_CLAIMS = {"energy_spread": 0.005, "step_down": -0.03, "step_up": 0.015, "minimal_speed": 0.7,
               "sensing_error": 0.01, "hip_force_ratio": 0.03}


def seed_claims(hopper=None, *, steps=200, start=START):
    """The seed's chapter-3 claims measured on ``hopper`` (default
    :func:`closest_seed_hopper`): a dict of

    - ``steps``: steps run from ``start`` (of ``steps``) and ``status``, how the run ended;
    - ``energy_spread``: range of the apex energy over the last 50 of them (J; seed: held);
    - ``hip_work``: the hip's work in the last stance (J) and ``hip_force_ratio``, the largest
      hip force over the largest leg force in it (seed Fig. 3.7: negligible);
    - ``shortest_leg``: the shortest leg length of the run over L0;
    - ``step_sequence``: whether it passes the seed's −1.5 cm step at 5 m and +1.5 cm at 10 m;
    - ``step_down``, ``step_up``: the largest single steps survived (m; seed −3 and +1.5 cm);
    - ``minimal_speed``: the slowest start speed it runs 40 steps from (m/s; seed 0.7);
    - ``sensing_error``: the apex-speed error it tolerates for 60 steps (seed about 1 %).

    Studies that cannot start (the hopper falls on flat ground) give NaN.
    """
    hopper = closest_seed_hopper() if hopper is None else hopper
    result = run(hopper, *start, steps=steps)
    s, tr = result.steps, result.trajectory
    n = int((s["status"].values == 0).sum())
    out = {"steps": n, "status": result.status.name, "energy_spread": math.nan, "hip_work": math.nan,
           "hip_force_ratio": math.nan,
           "shortest_leg": float(np.nanmin(tr.leg_length.values)) / hopper.leg.rest_length}
    if result.survived:
        out["energy_spread"] = float(np.ptp(s.energy.values[-50:]))
        out["hip_work"] = float(s.hip_work.values[-1])
        last = tr.where((tr.phase == 1) & (tr.step == s.sizes["step"] - 1), drop=True)
        hip = np.abs(last.spring_force + last.damper_force)
        out["hip_force_ratio"] = float(hip.max() / np.abs(last.leg_force).max())
    terrain = Terrain.steps([5.0, 10.0], [-0.015, 0.015])
    out["step_sequence"] = bool(run(hopper.replace(terrain=terrain), *start, steps=10_000, until_x=15.0,
                                    trajectory=False).survived)
    for direction in ("down", "up"):
        try:
            out[f"step_{direction}"] = float(largest_step(hopper, direction, start=start)["height"])
        except ValueError:
            out[f"step_{direction}"] = math.nan
    out["minimal_speed"] = minimal_speed(hopper, apex_height=start[0])
    out["sensing_error"] = tolerated_sensing_error(hopper, start=start) if result.survived else math.nan
    return out


def readings(hopper=None, *, stance_motors=None, dampers=None, steps=200, start=START):
    """:func:`seed_claims` for every reading of the stance motor and the damper, as an
    ``xarray.Dataset`` over (``stance_motor``, ``damper``)."""
    import xarray as xr

    from .hopper import DAMPERS, STANCE_MOTORS

    hopper = closest_seed_hopper() if hopper is None else hopper
    motors = list(STANCE_MOTORS if stance_motors is None else stance_motors)
    damps = list(DAMPERS if dampers is None else dampers)
    rows = {(m, d): seed_claims(hopper.replace(stance_motor=m, damper=d), steps=steps, start=start)
            for m in motors for d in damps}
    units = {"steps": "", "energy_spread": "J", "hip_work": "J", "hip_force_ratio": "1",
             "shortest_leg": "L0", "step_sequence": "", "step_down": "m", "step_up": "m",
             "minimal_speed": "m/s", "sensing_error": "1"}
    data = {name: (("stance_motor", "damper"),
                   np.array([[rows[m, d][name] for d in damps] for m in motors]), {"units": u})
            for name, u in units.items()}
    data["status"] = (("stance_motor", "damper"), np.array([[rows[m, d]["status"] for d in damps]
                                                            for m in motors]))
    return xr.Dataset(data, coords={"stance_motor": motors, "damper": damps},
                      attrs={"model": repr(hopper), "seed_claims": repr(SEED_CLAIMS)})


def seed_gaits(hopper=None, *, guesses: int = 10, heights=(0.1475, 0.19), stance_motors=None,
               dampers=None):
    """Does the hopper have a periodic gait at the energy of the seed's start apex, under
    each reading of the stance motor and the damper?  Newton (:func:`leglab.find_gait`)
    from ``guesses`` apexes along that energy, heights evenly in ``heights`` (m).

    Returns an ``xarray.Dataset`` over (``stance_motor``, ``damper``, ``guess``): the
    guess's ``guess_height`` and ``guess_speed``, the ``status`` found (``converged``,
    ``not_converged``, ``fell``, or ``falls_at_once`` where the first step from the guess
    falls), the gait's ``apex_height``, ``speed`` and ``spectral_radius`` (NaN without one).
    ``stance_motors`` and ``dampers`` default to all readings.
    """
    import dataclasses

    import xarray as xr

    from .controllers import PID
    from .gait import find_hopper_gait
    from .hopper import DAMPERS, STANCE_MOTORS

    hopper = seed_hopper() if hopper is None else hopper
    motors = tuple(STANCE_MOTORS if stance_motors is None else stance_motors)
    dampers = tuple(DAMPERS if dampers is None else dampers)
    for name, chosen, valid in (("stance_motors", motors, STANCE_MOTORS), ("dampers", dampers, DAMPERS)):
        bad = [c for c in chosen if c not in valid]
        if bad or not chosen:
            raise ValueError(f"{name} must be some of {', '.join(map(repr, valid))}; got {list(chosen)!r}")
    energy = float(hopper.energy(*START))
    if isinstance(hopper.controller, PID):
        hopper = hopper.replace(controller=dataclasses.replace(hopper.controller, setpoint=energy))
    ys = np.linspace(*heights, guesses)
    vs = np.sqrt(np.maximum(2 * (energy / hopper.mass - hopper.gravity * ys), 0.0))
    shape = (len(motors), len(dampers), guesses)
    status = np.full(shape, "", dtype=object)
    found = {k: np.full(shape, np.nan) for k in ("apex_height", "speed", "spectral_radius")}
    for i, motor in enumerate(motors):
        for j, damper in enumerate(dampers):
            h = hopper.replace(stance_motor=motor, damper=damper)
            for k, (y, v) in enumerate(zip(ys, vs)):
                if not v > 0:
                    status[i, j, k] = "falls_at_once"
                    continue
                try:
                    g = find_hopper_gait(h, float(y), float(v))
                except ValueError:
                    status[i, j, k] = "falls_at_once"
                    continue
                status[i, j, k] = g.status
                if g.converged:
                    found["apex_height"][i, j, k], found["speed"][i, j, k] = g.apex_height, g.speed
                    found["spectral_radius"][i, j, k] = g.spectral_radius
    dims = ("stance_motor", "damper", "guess")
    data = {"status": (dims, status.astype(str))} | {k: (dims, v) for k, v in found.items()}
    return xr.Dataset(data, coords={"stance_motor": list(motors), "damper": list(dampers),
                                    "guess": np.arange(guesses), "guess_height": ("guess", ys),
                                    "guess_speed": ("guess", vs)},
                      attrs={"energy": energy, "model": repr(hopper)})


# The hopper's design search moved to leglab.design (one module searches legs and hoppers,
# above both the hoppers and the maps it runs); these names still resolve here, with a
# DeprecationWarning.
_MOVED = ("DESIGN_BOUNDS", "DESIGN_CLAIMS", "design_search", "_pareto", "_meets")


def __getattr__(name):
    if name in _MOVED:
        import importlib
        import warnings

        warnings.warn(f"leglab.control.studies.{name} moved to leglab.design.{name}",
                      DeprecationWarning, stacklevel=2)
        return getattr(importlib.import_module("leglab.design"), name)
    raise AttributeError(f"module 'leglab.control.studies' has no attribute {name!r}")
