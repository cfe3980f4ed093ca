"""Every public function and constructor, walked with a table of bad values: each one is
refused before any work with a ValueError or TypeError whose message names the argument.

A public callable that takes numbers and is missing from the table fails
``test_every_public_callable_is_walked``, so a new one gets its row.
"""

import math

import numpy as np
import pytest

import leglab
from leglab.control import closest_seed_hopper

SLIP = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(68))
ENERGY = float(SLIP.energy(1.0, 5.0))
LEG = leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1)
DAMPED = SLIP.replace(leg=leglab.Damped(SLIP.leg, 20.0), touchdown_length=0.97, liftoff_length=1.0)

#: bad values by the kind of argument: a number (one value), a positive number, a count,
#: and a value that may be an array (a batch's starts: no list case)
BAD = {
    "number": [True, "1.0", math.nan, math.inf, [1.0, 2.0]],
    "positive": [True, "1.0", math.nan, math.inf, [1.0, 2.0], -1.0, 0.0],
    "batch": [True, "1.0", math.nan, math.inf, -1.0],
    "nonnegative": [True, "1.0", math.nan, math.inf, [1.0, 2.0], -1.0],
    "count": [True, 2.5, "3", -1, 0],
}


def _gait():
    return leglab.find_gait(SLIP, 0.97, float(SLIP.speed_at(0.97, ENERGY)))


def _trajectory():
    return leglab.simulate(SLIP, 1.0, 5.0)


#: name: (call taking the arguments as keywords, the valid arguments, {argument: kind})
CASES = {
    "step": (lambda **k: leglab.step(SLIP, **k), dict(apex_height=1.0, speed=5.0),
             {"apex_height": "batch", "speed": "batch", "rtol": "positive", "atol": "positive"}),
    "steps_to_fall": (lambda **k: leglab.steps_to_fall(SLIP, **k), dict(apex_height=1.0, speed=5.0, max_steps=5),
                      {"apex_height": "batch", "speed": "batch", "max_steps": "count"}),
    "simulate": (lambda **k: leglab.simulate(SLIP, **k), dict(apex_height=1.0, speed=5.0, steps=1),
                 {"apex_height": "number", "speed": "number", "steps": "count", "dt": "positive"}),
    "find_gait": (lambda **k: leglab.find_gait(SLIP, **k), dict(apex_height=0.97, speed=5.1),
                  {"apex_height": "positive", "speed": "positive", "period": "count",
                   "max_iterations": "count"}),
    "gaits": (lambda **k: leglab.gaits(DAMPED, **k), dict(apex_height=(0.93, 1.0), speed=(4.5, 5.5), points=2),
              {"points": "count", "period": "count"}),
    "fixed_points": (lambda **k: leglab.fixed_points(SLIP, **k), dict(energy=ENERGY, samples=20),
                     {"energy": "positive", "samples": "count", "xtol": "positive"}),
    "apex_map": (lambda **k: leglab.apex_map(SLIP, **k), dict(apex_height=[1.0], energy=ENERGY),
                 {"energy": "positive", "rtol": "positive"}),
    "continue_gait": (lambda **k: leglab.continue_gait(_gait(), SLIP, "angle_of_attack", **k),
                      dict(stop=1.25, max_points=3), {"stop": "number", "step": "positive",
                                                       "max_points": "count"}),
    "stability_map": (lambda **k: leglab.stability_map(SLIP, {"angle_of_attack": [1.1, 1.2]}, **k),
                      dict(speed=5.0), {"speed": "positive", "apex_height": "positive", "max_steps": "count",
                                        "samples": "count", "block_size": "count"}),
    "basin": (lambda **k: leglab.basin(SLIP, [0.95, 1.0], [5.0, 5.2], **k), dict(max_steps=5),
              {"max_steps": "count", "settle_tol": "positive"}),
    "basin_extent": (lambda **k: leglab.basin_extent(SLIP, _gait(), **k), dict(max_steps=10, samples=8),
                     {"max_steps": "count", "resolution": "positive", "samples": "count"}),
    "rough_ground": (lambda **k: leglab.rough_ground(SLIP, (1.0, 5.0), **k), dict(sigma=0.01, trials=3, max_steps=5),
                     {"sigma": "positive", "trials": "count", "max_steps": "count", "level": "positive",
                      "patch": "positive"}),
    "gait_sensitivity": (lambda **k: leglab.gait_sensitivity(_gait(), **k), dict(steps=10), {"steps": "count"}),
    "recovery_steps": (lambda **k: leglab.recovery_steps(_gait(), **k), dict(push=0.01),
                       {"push": "number", "ground": "number", "tol": "positive", "max_steps": "count"}),
    "stability_boundary": (lambda **k: leglab.stability_boundary(
        SLIP, {"angle_of_attack": (1.0, 1.3), "stiffness": (1e4, 3e4)}, **k), dict(speed=5.0),
        {"speed": "positive", "step": "positive", "max_points": "count"}),
    "animate": (lambda **k: leglab.animate(_trajectory(), "/tmp/leglab_adversarial.gif", **k), dict(fps=5.0),
                {"fps": "positive", "speed": "positive", "dpi": "count"}),
    "Telescopic": (lambda **k: leglab.Telescopic(**k), dict(rest_length=1.0, stiffness=2e4),
                   {"rest_length": "positive", "stiffness": "positive"}),
    "Pantograph": (lambda **k: leglab.Pantograph(**k), dict(rest_length=0.16, nu2=0.5, d14=0.1, spring_stiffness=3e3),
                   {"rest_length": "positive", "nu2": "positive", "d14": "positive",
                    "spring_stiffness": "positive", "preload": "number"}),
    "PowerLaw": (lambda **k: leglab.PowerLaw(**k), dict(rest_length=1.0, stiffness=2e4, exponent=1.5),
                 {"rest_length": "positive", "stiffness": "positive", "exponent": "positive"}),
    "TwoSegment": (lambda **k: leglab.TwoSegment(**k),
                   dict(thigh_length=0.5, shank_length=0.5, knee_stiffness=500.0, rest_angle=2.8),
                   {"thigh_length": "positive", "shank_length": "positive", "knee_stiffness": "positive",
                    "rest_angle": "positive"}),
    "Damped": (lambda **k: leglab.Damped(SLIP.leg, **k), dict(damping=10.0), {"damping": "number"}),
    "Tabulated": (lambda **k: leglab.Tabulated(**k),
                  dict(lengths=np.linspace(0.6, 1.0, 10), forces=np.linspace(8e3, 0.0, 10)), {}),
    "SpringMass": (lambda **k: leglab.SpringMass(SLIP.leg, **k), dict(mass=80.0, angle_of_attack=1.2),
                   {"mass": "positive", "angle_of_attack": "positive", "touchdown_length": "positive",
                    "liftoff_length": "positive", "gravity": "positive", "retraction_speed": "number"}),
    "ControlledHopper": (lambda **k: leglab.ControlledHopper(LEG, **k), dict(angle_of_attack=1.29),
                         {"angle_of_attack": "positive", "mass": "positive", "leg_mass": "positive",
                          "rotational_stiffness": "nonnegative", "rotational_damping": "number",
                          "touchdown_length": "positive", "swing_fraction": "positive"}),
    "PID": (lambda **k: leglab.PID(**k), dict(), {"kp": "number", "ki": "number", "kd": "number",
                                                  "setpoint": "positive"}),
    "Terrain": (lambda **k: leglab.Terrain(**k), dict(x=[0.0, 1.0], z=[0.0, 0.0]), {}),
    "Quadruped": (lambda **k: leglab.Quadruped(LEG, LEG, **k),
                  dict(mass=20.0, pitch_inertia=1.0, front_distance=0.25, hind_distance=0.25,
                       front_angle=1.2, hind_angle=1.2),
                  {"mass": "positive", "pitch_inertia": "positive", "front_distance": "positive",
                   "hind_distance": "positive", "front_angle": "positive", "hind_angle": "positive",
                   "front_touchdown_length": "positive", "hind_liftoff_length": "positive",
                   "gravity": "positive", "pitch_limit": "positive", "front_retraction_speed": "number",
                   "hind_retraction_speed": "number"}),
    "scout_quadruped": (lambda **k: leglab.scout_quadruped(**k), dict(),
                        {"mass": "positive", "pitch_inertia": "positive", "front_angle": "positive",
                         "dimensionless_inertia": "positive"}),
    "cheetah_quadruped": (lambda **k: leglab.cheetah_quadruped(**k), dict(),
                          {"mass": "positive", "hind_distance": "positive", "angle": "positive"}),
    "froude": (lambda **k: leglab.froude(**k), dict(speed=1.25, leg_length=0.16),
               {"speed": "batch", "leg_length": "positive", "gravity": "positive"}),
    "save": (lambda **k: leglab.save(**k), dict(ds=None, path="/tmp/x.nc"), {}),
    "load": (lambda **k: leglab.load(**k), dict(path="/tmp/leglab_adversarial_none.nc"), {}),
}

#: public names that are results (made by leglab, not by users), protocols or enums
NOT_WALKED = {"AbstractLeg", "ApexMap", "BasinExtent", "Bifurcation", "Branch", "FallResult",
              "FixedPoint", "FixedPoints", "Gait", "InterruptedSweepWarning", "LiftoffReason", "Model",
              "Quantity", "SectionMap", "StepResult", "StepStatus", "Trajectory", "STANDARD_GRAVITY",
              "__version__"}


def test_every_public_callable_is_walked():
    assert set(leglab.__all__) - NOT_WALKED == set(CASES), set(leglab.__all__) - NOT_WALKED ^ set(CASES)


def _cases():
    for name, (call, valid, kinds) in CASES.items():
        for argument, kind in kinds.items():
            for value in BAD[kind]:
                yield pytest.param(name, argument, value, id=f"{name}-{argument}-{value!r}")


@pytest.mark.parametrize("name, argument, value", list(_cases()))
def test_a_bad_value_is_refused_naming_its_argument(name, argument, value):
    call, valid, _ = CASES[name]
    with pytest.raises((ValueError, TypeError), match=argument):
        call(**(valid | {argument: value}))


@pytest.mark.parametrize("runner, start", [
    (leglab.SpringMass(leglab.Telescopic(1.0, 1e150), 80.0, 1.2), (1.0, 5.0)),
    (leglab.SpringMass(leglab.Telescopic(1.0, 2e4), 1e-200, 1.2), (1.0, 5.0)),
    (SLIP, (1.0, 1e150)),
    (leglab.SpringMass(leglab.Telescopic(1e200, 2e4), 80.0, 1.2), (1e200, 5.0)),
])
def test_absurd_values_that_pass_validation_end_in_a_status(runner, start):
    """Values inside the checked ranges but far outside any runner (a stiffness of 1e150, a
    mass of 1e-200, a speed of 1e150, lengths of 1e200) looped in the compiled kernels without
    end, and Ctrl-C could not stop them.  Every integration now has a step budget: each call
    returns, with a status."""
    one = leglab.step(runner, *start)
    assert isinstance(one.status, leglab.StepStatus)
    batch = leglab.steps_to_fall(runner, np.full(3, start[0]), np.full(3, start[1]), max_steps=3)
    assert batch.status.shape == (3,)


def test_tolerances_that_are_not_numbers_are_refused():
    for call in (lambda: leglab.apex_map(SLIP, [1.0], ENERGY, rtol=math.nan),
                 lambda: leglab.fixed_points(SLIP, ENERGY, atol="1e-14"),
                 lambda: SLIP.section_map(np.array([[1.0, 5.0]]), rtol=math.nan)):
        with pytest.raises(ValueError, match="tol must"):
            call()


def test_a_grid_too_large_for_memory_is_refused_before_its_runners_are_built(monkeypatch):
    """10^10 points over two leg parameters: refused before one of its legs is built (building
    its 10^10 legs first took minutes before the refusal)."""
    from leglab.sweep import maps as maps_module

    def no_leg(*args, **kwargs):
        raise AssertionError("a leg of the grid was built before the memory check")

    monkeypatch.setattr(maps_module, "build_leg", no_leg)
    sweep = {"k10": np.linspace(100.0, 1000.0, 100_000), "nu2": np.linspace(0.3, 0.6, 100_000)}
    with pytest.raises(ValueError, match=r"100000 × 100000 = 10,000,000,000 points would need"):
        leglab.stability_map(leglab.SpringMass(LEG, 0.5, 1.2), sweep, speed=1.5)


def test_a_first_passage_histogram_has_a_bounded_number_of_bars():
    import xarray as xr

    import leglab.plot as lp

    steps = np.random.default_rng(0).integers(0, 40_001, 500)
    runs = xr.Dataset({"steps": ("trial", steps)},
                      attrs={"max_steps": 40_000, "sigma": 0.001, "mfpt": 100.0, "mfpt_low": 90.0,
                             "mfpt_high": 110.0})
    ax = lp.first_passage(runs)
    (bars,) = ax.patches  # one artist
    counts, edges = bars.get_data().values, bars.get_data().edges
    assert len(counts) <= lp.robustness.MAX_BARS and counts.sum() == 500
    assert np.all(np.diff(edges) == np.diff(edges)[0]) and float(np.diff(edges)[0]).is_integer()


def test_a_batch_in_chunks_gives_the_same_numbers(monkeypatch):
    from leglab import stepping

    y = np.linspace(0.95, 1.3, 37)
    whole = leglab.steps_to_fall(SLIP, y, 5.0, max_steps=10)
    one = leglab.step(SLIP, y, 5.0)
    monkeypatch.setattr(stepping, "CHUNK", 5)
    chunked = leglab.steps_to_fall(SLIP, y, 5.0, max_steps=10)
    np.testing.assert_array_equal(chunked.steps, whole.steps)
    np.testing.assert_array_equal(chunked.apex_height, whole.apex_height)
    np.testing.assert_array_equal(leglab.step(SLIP, y, 5.0).apex_height, one.apex_height)


def test_ctrl_c_stops_a_long_batch():
    """SIGINT in the middle of a batch of steps that takes half a minute: the process ends
    with KeyboardInterrupt within seconds (a single compiled call could not be stopped)."""
    import signal
    import subprocess
    import sys
    import textwrap
    import time

    script = textwrap.dedent("""
        import numpy as np, leglab
        slip = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, 1.18682)
        print("ready", flush=True)
        leglab.steps_to_fall(slip, np.full(4_000_000, 1.0), 5.0, max_steps=25)
        print("finished", flush=True)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    assert proc.stdout.readline().strip() == "ready"
    time.sleep(3.0)
    proc.send_signal(signal.SIGINT)
    try:  # (the whole batch takes 50-100 s on two cores; one chunk a second or two)
        out, err = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise AssertionError("Ctrl-C did not stop the batch") from None
    assert "finished" not in out and "KeyboardInterrupt" in err
