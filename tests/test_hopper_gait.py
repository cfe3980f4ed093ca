"""Periodic gaits of the controlled hopper: fixed points of the closed loop and its multipliers."""

import math

import numpy as np
import pytest

import leglab
from leglab.control import PID, ControlledHopper, FixedLiftoff, HopperGait, Terrain, closest_seed_hopper, run
from leglab.control.gait import continue_hopper_gait, find_hopper_gait

LEG = leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1)


@pytest.fixture(scope="module")
def closest_gait():
    return leglab.find_gait(closest_seed_hopper(), 0.155, 1.0)


def test_gait_repeats_under_run(closest_gait):
    """The gait's lift-off comes back after every step, in the compiled loop and in the
    Python one (the issue's test: to 1e-9 m)."""
    gait = closest_gait
    assert isinstance(gait, HopperGait) and gait.converged and gait.residual < 1e-9
    for trajectory in (False, True):
        steps = gait.run(steps=4, trajectory=trajectory).steps
        assert steps.status.values.tolist() == [0] * 4
        assert np.max(np.abs(steps.apex_height.values - gait.apex_height)) < 1e-9
        assert np.max(np.abs(steps.speed.values - gait.speed)) < 1e-9
        assert np.max(np.abs(steps.energy.values - gait.energy)) < 1e-9


def test_multipliers_rule_how_fast_a_disturbance_dies(closest_gait):
    """Independent of the Jacobian: a small disturbance of the gait decays, over many steps,
    at the rate of the largest multiplier's modulus (the closed loop's own steps)."""
    gait = closest_gait
    rho = gait.spectral_radius
    assert gait.stable and 0.5 < rho < 1.0
    assert gait.multiplier_error < 1e-2
    moved = dataclass_replace(gait.state, vx=gait.state.vx * (1 + 1e-5))
    steps = run(gait.hopper, start=moved, steps=160, trajectory=False, rtol=gait.rtol, atol=gait.atol).steps
    d = np.hypot(steps.apex_height.values - gait.apex_height, steps.speed.values - gait.speed)
    # the envelope: the largest deviation in a window of 20 steps, 60 and 140 steps on
    early, late = np.max(d[60:80]), np.max(d[140:160])
    rate = (late / early) ** (1 / 80)
    assert rate == pytest.approx(rho, abs=0.01)


def test_the_two_step_map_of_the_gait_has_its_multipliers_squared(closest_gait):
    """A period-1 gait is a fixed point of the two-step map too, whose multipliers are the
    squares of the one-step map's (an independent ARPACK run on a different map): measured
    2.4e-3 apart for the leading pair, against estimated errors of 7e-4 and 1e-3."""
    twice = find_hopper_gait(closest_gait.hopper, start=closest_gait.state, period=2)
    assert twice.converged and twice.period == 2
    assert twice.apex_height == pytest.approx(closest_gait.apex_height, abs=1e-9)
    squared = closest_gait.multipliers[:6] ** 2
    for m in twice.multipliers[:4]:
        assert np.min(np.abs(squared - m)) < 5e-3


def dataclass_replace(obj, **changes):
    import dataclasses

    return dataclasses.replace(obj, **changes)


def test_every_reading_with_the_relative_damper_has_a_gait_that_repeats():
    """Newton converges from the seed's start for each stance motor and controller of the
    closest configuration (the replaying motor, the sweep, the model, the motor off, a fixed
    lift-off, a PID without its integral, an ideal swing), and each gait repeats."""
    from leglab.control import closest_seed_hopper as closest

    for hopper in (closest(stance_motor="sweep"), closest(stance_motor="model"), closest(stance_motor="off"),
                   closest(controller=FixedLiftoff()), closest(controller=PID(ki=0.0)),
                   closest(ideal_swing=True)):
        gait = leglab.find_gait(hopper, 0.155, 1.0)
        assert gait.converged, hopper
        steps = gait.run(steps=2, trajectory=False).steps
        assert np.max(np.abs(steps.apex_height.values - gait.apex_height)) < 1e-9


def test_passive_hopper_has_the_passive_runners_gait_and_multiplier():
    """With the leg placed at α0, no hip torque in stance and L_lo = L_td, the hopper is the
    passive runner: its gait is the runner's fixed point at the same energy, and its
    multipliers are the runner's (from the variational equations), the energy's 1 and zeros."""
    hopper = ControlledHopper(LEG, math.radians(65), touchdown_length=0.16, retraction=0.0,
                              swing_fraction=1e-9, stance_motor="off", ideal_swing=True,
                              controller=FixedLiftoff())
    gait = leglab.find_gait(hopper, 0.147, 1.58)
    assert gait.converged
    runner = leglab.SpringMass(LEG, 0.5, math.radians(65))
    passive = leglab.find_gait(runner, gait.apex_height, gait.speed)
    assert passive.converged
    assert gait.apex_height == pytest.approx(passive.apex_height, abs=1e-9)
    assert gait.speed == pytest.approx(passive.speed, abs=1e-9)
    lam = passive.multipliers[~passive.trivial][0]
    big = gait.multipliers[np.abs(gait.multipliers) > 1e-3]  # (the rest: zeros, to the differences)
    assert len(big) == 2
    assert np.min(np.abs(big - 1.0)) < 1e-5
    assert np.min(np.abs(big - lam)) < 1e-5


def test_continuation_follows_the_gait_and_each_point_is_a_gait(closest_gait):
    """Down in d_rot the gait loses its stability where a complex pair leaves the unit circle
    (a Neimark-Sacker point, located on the closed loop's whole state); the gait there is the
    hopper's, with that pair on the circle, and the last point is the hopper's gait at 0.008."""
    branch = leglab.continue_gait(closest_gait, closest_gait.hopper, "rotational_damping", 0.008,
                                  step=0.25)
    assert branch.attrs["end"] == "interval_end"
    d = branch.rotational_damping.values
    assert d[-1] == pytest.approx(0.008)
    assert np.all(branch.residual.values < 1e-9)
    rho = branch.spectral_radius.values
    (ns,) = branch.bifurcations
    assert ns.kind == "neimark_sacker" and branch.attrs["crossings"] == [ns.value]
    assert branch.stable.values.tolist() == (rho < 1).tolist()
    plain = branch.label.values != "neimark_sacker"  # (the located point is a point too)
    d, rho = d[plain], rho[plain]
    k = int(np.flatnonzero(rho >= 1)[0])
    assert rho[k - 1] < 1 <= rho[k] and d[k] < ns.value < d[k - 1]
    at = ns.gait  # the hopper's own gait there, from Newton on its step map
    assert isinstance(at, HopperGait) and at.converged
    lead = at.multipliers[0]
    assert abs(abs(lead) - 1.0) < 1e-3 and abs(lead.imag) > 0.1
    hopper = closest_gait.hopper.replace(rotational_damping=0.008)
    last = leglab.find_gait(hopper, float(branch.apex_height[-1]), float(branch.speed[-1]))
    assert last.converged and not last.stable
    assert last.apex_height == pytest.approx(float(branch.apex_height[-1]), abs=1e-8)


@pytest.mark.slow
def test_continuation_ends_at_the_fold_when_told_not_to_turn(closest_gait):
    """Up in d_rot the stable gait meets an unstable one at a fold near 0.01244 N·m·s/rad
    (a multiplier through +1 where d_rot turns); without turning, the branch ends there."""
    branch = leglab.continue_gait(closest_gait, closest_gait.hopper, "rotational_damping", 0.014,
                                  step=0.25, turn_folds=False)
    assert branch.attrs["end"] == "fold"
    d, y = branch.rotational_damping.values, branch.apex_height.values
    (fold,) = branch.bifurcations
    assert fold.kind == "fold" and 0.0124 < fold.value < 0.01245 and d[-1] == fold.value
    assert branch.stable.values[:-1].all() and abs(branch.spectral_radius.values[-1] - 1) < 1e-3
    assert np.all(np.diff(y) > 0)  # (the other gait lies 3 mm higher at d_rot 0.012)


@pytest.mark.slow
def test_continuation_turns_the_fold_onto_the_unstable_gait(closest_gait):
    """The branch goes on through the fold near 0.01244: d_rot turns there, a multiplier
    passes through +1 at the turn, and the branch comes back down in d_rot on the unstable
    gait, higher in apex, which is a gait of the hopper there apart from the stable one."""
    branch = leglab.continue_gait(closest_gait, closest_gait.hopper, "rotational_damping", 0.014,
                                  step=0.25, max_points=8)
    assert branch.attrs["end"] in ("interval_end", "max_points")
    d, y = branch.rotational_damping.values, branch.apex_height.values
    rho, v = branch.spectral_radius.values, branch.speed.values
    (fold,) = branch.attrs["folds"]
    assert 0.0124 < fold < 0.01245
    k = int(np.argmax(d))
    assert 0 < k < len(d) - 2 and d[k] <= fold + 1e-7
    assert np.all(np.diff(d[:k + 1]) > 0) and np.all(np.diff(d[k:]) < 0)
    assert np.all(np.diff(y) > 0)  # up in apex all along: around the fold, not back down
    assert np.all(rho[:k - 1] < 1) and np.all(rho[k + 1:] > 1)
    assert np.all(branch.residual.values < 1e-9)
    hopper = closest_gait.hopper.replace(rotational_damping=float(d[-1]))
    unstable = leglab.find_gait(hopper, float(y[-1]), float(v[-1]))
    assert unstable.converged and not unstable.stable
    assert unstable.apex_height == pytest.approx(float(y[-1]), abs=1e-8)
    stable = leglab.find_gait(hopper, 0.155, 1.0)
    assert stable.converged and stable.stable and stable.apex_height < y[-1] - 1e-3


def test_the_guess_energy_is_the_gaits_set_point(closest_gait):
    pid = closest_gait.hopper.controller
    assert isinstance(pid, PID)
    assert pid.setpoint == pytest.approx(float(closest_seed_hopper().energy(0.155, 1.0)))
    assert closest_gait.energy == pytest.approx(pid.setpoint, abs=1e-9)  # (the PID's sum holds it)


class _Python:
    def reset(self, setpoint):
        pass

    def liftoff_length(self, energy, hopper):
        return hopper.touchdown_length


@pytest.mark.parametrize("make, match", [
    (lambda: leglab.find_gait(closest_seed_hopper(terrain=Terrain.steps([1.0], [0.01])), 0.155, 1.0),
     "gaits of the controlled hopper need flat ground"),
    (lambda: leglab.find_gait(closest_seed_hopper(controller=_Python()), 0.155, 1.0),
     r"need a built-in controller \(PID, FixedLiftoff\)"),
    (lambda: leglab.find_gait(closest_seed_hopper(), 0.155, 1.0, period=0), "period must be an integer >= 1"),
    (lambda: leglab.find_gait(closest_seed_hopper(), 0.155, -1.0), "speed must be > 0"),
    (lambda: find_hopper_gait(closest_seed_hopper(), 0.155, 1.0, rtol=1e-10),
     r"rtol must be in \[1e-14, 1e-11\]; got 1e-10 \(the gait's Newton needs the closed loop this tight\)"),
    (lambda: run(closest_seed_hopper(), 0.155, 1.0, start=object()), "give either start or apex_height"),
    (lambda: run(closest_seed_hopper(), start=object()), "start must be a leglab.control.HopperState"),
    (lambda: run(closest_seed_hopper()), "run needs the start apex"),
])
def test_bad_input(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_continuation_bad_input(closest_gait):
    with pytest.raises(ValueError, match="parameter must be one of 'angle_of_attack'"):
        continue_hopper_gait(closest_gait, "mass", 1.0)
    with pytest.raises(ValueError, match=r"swing_fraction must be in \(0, 1\]"):
        continue_hopper_gait(closest_gait, "swing_fraction", 1.5)
    with pytest.raises(ValueError, match=r"step must be in \(0, 0.5\]"):
        continue_hopper_gait(closest_gait, "swing_fraction", 0.7, step=2.0)
    with pytest.raises(ValueError, match="turn_folds must be True, False or None; got .yes."):
        continue_hopper_gait(closest_gait, "swing_fraction", 0.7, turn_folds="yes")


def test_seed_table_has_no_gait_at_its_energy():
    """The issue's question, coarsely: at Table 3.3's values and its start's energy, Newton
    finds no gait from guesses along that energy under the replaying motor with either damper
    (the docs' table has the full search); the closest configuration has one."""
    from leglab.control import studies

    ds = studies.seed_gaits(guesses=4, stance_motors=["replay"])
    assert ds.attrs["energy"] == pytest.approx(1.010275)
    assert not np.any(ds.status.values == "converged") and np.all(np.isnan(ds.apex_height))
    closest = studies.seed_gaits(closest_seed_hopper(), guesses=2, heights=(0.155, 0.16),
                                 stance_motors=["replay"], dampers=["relative"])
    assert np.any(closest.status.values == "converged")
    with pytest.raises(ValueError, match="stance_motors must be some of 'replay'"):
        studies.seed_gaits(stance_motors=["hold"])
