"""Every public constructor and function rejects bad input, naming the parameter,
the value and the valid range, before any work."""

import math

import numpy as np
import pytest

import leglab

LEG = leglab.Telescopic(1.0, 20e3)
RUNNER = leglab.SpringMass(LEG, 80.0, math.radians(68))


@pytest.mark.parametrize("kwargs, match", [
    (dict(rest_length=0.0, stiffness=1.0), r"rest_length must be > 0 m; got 0\.0"),
    (dict(rest_length=1.0, stiffness=-5.0), r"stiffness must be > 0 N/m; got -5\.0"),
    (dict(rest_length=float("nan"), stiffness=1.0), r"rest_length must be finite"),
    (dict(rest_length="long", stiffness=1.0), r"rest_length must be a real number"),
])
def test_telescopic(kwargs, match):
    with pytest.raises(ValueError, match=match):
        leglab.Telescopic(**kwargs)


@pytest.mark.parametrize("kwargs, match", [
    (dict(nu2=1.2), r"nu2 must be in \(0, 1\); got 1\.2"),
    (dict(nu2=0.0), r"nu2 must be in \(0, 1\)"),
    (dict(d14=0.6), r"d14 must be in \(0, 0\.5\]; got 0\.6 \(the spring attachment"),
    (dict(d14=0.0), r"d14 must be in"),
    (dict(spring_stiffness=0.0), r"spring_stiffness must be > 0 N/m"),
    (dict(preload=2.0), r"preload must be in \[0, 1\); got 2\.0 \(a fraction"),
    (dict(preload=-0.01), r"preload must be in \[0, 1\)"),
    (dict(rest_length=-0.16), r"rest_length must be > 0 m"),
])
def test_pantograph(kwargs, match):
    args = dict(rest_length=0.16, nu2=0.5, d14=0.1, spring_stiffness=4000.0) | kwargs
    with pytest.raises(ValueError, match=match):
        leglab.Pantograph(**args)


def test_pantograph_from_k10():
    with pytest.raises(ValueError, match=r"k10 must be > 0 N/m; got 0\.0"):
        leglab.Pantograph.from_k10(0.0, rest_length=0.16, nu2=0.5, d14=0.1)


@pytest.mark.parametrize("kwargs, match", [
    (dict(mass=0.0), r"mass must be > 0 kg; got 0\.0"),
    (dict(angle_of_attack=68.0), r"angle_of_attack must be in \(0, 1\.5708\) rad; got 68\.0 \(degrees\? use numpy\.radians\)"),
    (dict(angle_of_attack=0.0), r"angle_of_attack must be in \(0, 1\.5708\) rad; got 0\.0$"),
    (dict(angle_of_attack=math.pi / 2), r"angle_of_attack must be in"),
    (dict(touchdown_length=1.1), r"touchdown_length must be in \(0, 1\] m; got 1\.1"),
    (dict(liftoff_length=-0.1), r"liftoff_length must be in \(0, 1\] m"),
    (dict(leg="spring"), r"leg must be a leglab leg model"),
    (dict(gravity=0.0), r"gravity must be > 0"),
])
def test_spring_mass(kwargs, match):
    args = dict(leg=LEG, mass=80.0, angle_of_attack=1.2) | kwargs
    with pytest.raises(ValueError, match=match):
        leglab.SpringMass(**args)


def test_touchdown_length_below_pantograph_range():
    leg = leglab.Pantograph(0.16, 0.3, 0.1, 4000.0)  # shortest length |j - h| = 0.064 m
    with pytest.raises(ValueError, match=r"touchdown_length must be in \(0\.064, 0\.16\] m; got 0\.05"):
        leglab.SpringMass(leg, 0.5, 1.2, touchdown_length=0.05)


@pytest.mark.parametrize("call", [leglab.step, leglab.steps_to_fall])
def test_stepping(call):
    with pytest.raises(ValueError, match=r"apex_height must be >= the touchdown height .* = 0\.927184 m; got 0\.9 m"):
        call(RUNNER, 0.9, 5.0)
    with pytest.raises(ValueError, match=r"speed must be > 0 m/s; got -1\.0"):
        call(RUNNER, 1.0, -1.0)
    with pytest.raises(ValueError, match=r"apex_height must be finite"):
        call(RUNNER, np.array([1.0, np.inf]), 5.0)
    with pytest.raises(ValueError, match=r"model must be a leglab.SpringMass"):
        call(LEG, 1.0, 5.0)
    with pytest.raises(ValueError, match=r"rtol must be in \[1e-14, 0\.001\]"):
        call(RUNNER, 1.0, 5.0, rtol=0.1)
    with pytest.raises(ValueError, match=r"do not broadcast"):
        call(RUNNER, np.ones(3), np.ones(4))


def test_steps_to_fall_max_steps():
    with pytest.raises(ValueError, match=r"max_steps must be an integer >= 1; got 0"):
        leglab.steps_to_fall(RUNNER, 1.0, 5.0, max_steps=0)


def test_leg_length_range():
    with pytest.raises(ValueError, match=r"length must be in \(0, 1\] m for this leg"):
        LEG.force(1.5)


def test_simulate():
    with pytest.raises(ValueError, match=r"steps must be an integer >= 1"):
        leglab.simulate(RUNNER, 1.0, 5.0, steps=0)
    with pytest.raises(ValueError, match=r"dt must be > 0 s"):
        leglab.simulate(RUNNER, 1.0, 5.0, dt=0.0)


DAMPED = RUNNER.replace(leg=leglab.Damped(LEG, 300.0))
PUSHING = RUNNER.replace(touchdown_length=0.96, liftoff_length=0.98)


@pytest.mark.parametrize("call, match", [
    (lambda: leglab.fixed_points(DAMPED, 5000.0), r"fixed_points needs an energy-conservative runner"
                                                  r".*damped \(damping = 300 N·s/m\)"),
    (lambda: leglab.apex_map(DAMPED, [0.95], 5000.0), r"apex_map needs an energy-conservative"),
    (lambda: leglab.fixed_points(PUSHING, 5000.0), r"lift-off length \(0\.98 m\) differs from the "
                                                   r"touchdown length \(0\.96 m\)"),
    (lambda: leglab.stability_map(DAMPED, {"angle_of_attack": np.radians([66, 68])}, speed=5.0,
                                  method="apex_map"), r"method='apex_map'\) needs an energy-cons"),
    (lambda: leglab.stability_map(RUNNER.replace(leg=leglab.Damped(LEG, 0.0)),
                                  {"damping": np.array([0.0, 10.0])}, speed=5.0,
                                  method="apex_map"), r"damping = 10 N·s/m"),
    (lambda: leglab.stability_map(RUNNER, {"liftoff_length": np.array([0.9, 1.0])}, speed=5.0,
                                  method="apex_map"), r"swept liftoff_length differs"),
])
def test_fixed_energy_analysis_refuses_runners_that_do_not_conserve_energy(call, match):
    """Apex maps at fixed energy would report 'stable fixed points' that are no gaits."""
    assert not DAMPED.conservative and not PUSHING.conservative and RUNNER.conservative
    with pytest.raises(ValueError, match=match):
        call()
    # counting steps works for any runner: this one loses energy until it falls
    fall = leglab.steps_to_fall(DAMPED, 1.0, 5.0)
    assert 1 < fall.steps < 25 and fall.status.failed
