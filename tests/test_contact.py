"""Unilateral contact: the foot leaves the ground when the leg stops pushing.

The reference below is written here from the model (docs/model.md §1 and §6), sharing
nothing with leglab's engine: SciPy's DOP853 at tight tolerance with a terminal
event for the lift-off length and another for the axial force reaching zero.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import leglab
from leglab import LiftoffReason, StepStatus

G = 9.81


def unilateral_step(force, *, mass, angle, l_td, l_lo, apex_height, speed, g=G, unload=True,
                    rtol=1e-12):
    """One apex-to-apex step with ``force(L, dL/dt)``; stance ends at the lift-off
    length or (with ``unload``) where the force reaches zero, whichever comes first."""
    y_td = l_td * math.sin(angle)
    t_down = math.sqrt(2 * (apex_height - y_td) / g)
    s0 = [-l_td * math.cos(angle), y_td, speed, -g * t_down]

    def axial(s):
        x, z, vx, vz = s
        L = math.hypot(x, z)
        return force(L, (x * vx + z * vz) / L), L

    def rhs(t, s):
        f, L = axial(s)
        return [s[2], s[3], f * s[0] / (mass * L), f * s[1] / (mass * L) - g]

    def at_length(t, s):
        return math.hypot(s[0], s[1]) - l_lo
    at_length.terminal, at_length.direction = True, 1

    def unloaded(t, s):
        return axial(s)[0]
    unloaded.terminal, unloaded.direction = True, -1

    def ground(t, s):
        return s[1]
    ground.terminal, ground.direction = True, -1

    def never(t, s):
        return 1.0

    sol = solve_ivp(rhs, (0.0, 5.0), s0, method="DOP853", rtol=rtol, atol=1e-14,
                    events=(at_length, unloaded if unload else never, ground))
    hit = [k for k in range(3) if len(sol.t_events[k])]
    if sol.status != 1 or hit[0] == 2:
        return None
    reason = ("length", "force")[hit[0]]
    x, z, vx, vz = sol.y_events[hit[0]][0]
    if vz <= 0:
        return None
    return {"apex_height": z + vz * vz / (2 * g), "speed": vx, "reason": reason,
            "stance_time": sol.t_events[hit[0]][0]}


def damped_slip(d):
    return leglab.SpringMass(leglab.Damped(leglab.Telescopic(1.0, 20e3), d), 80.0, math.radians(68))


@pytest.mark.parametrize("damping", [300.0, 1500.0])
def test_damped_leg_leaves_the_ground_when_its_force_vanishes(damping):
    """The issue's case: 20 kN/m, 80 kg, 68°, 5 m/s, d = 300 and 1500 N·s/m."""
    runner = damped_slip(damping)
    ref = unilateral_step(lambda L, dL: 20e3 * (1.0 - L) - damping * dL, mass=80.0,
                          angle=math.radians(68), l_td=1.0, l_lo=1.0, apex_height=1.0, speed=5.0)
    assert ref is not None and ref["reason"] == "force"
    r = leglab.step(runner, 1.0, 5.0)
    assert r.status is StepStatus.OK
    assert r.liftoff is LiftoffReason.FORCE
    assert r.apex_height == pytest.approx(ref["apex_height"], abs=1e-8)
    assert r.speed == pytest.approx(ref["speed"], abs=1e-8)
    assert r.stance_time == pytest.approx(ref["stance_time"], abs=1e-9)


def test_undamped_spring_lifts_off_at_its_length():
    runner = damped_slip(0.0)
    r = leglab.step(runner, 1.0, 5.0)
    assert r.liftoff is LiftoffReason.LENGTH
    ref = unilateral_step(lambda L, dL: 20e3 * (1.0 - L), mass=80.0, angle=math.radians(68),
                          l_td=1.0, l_lo=1.0, apex_height=1.0, speed=5.0)
    assert r.apex_height == pytest.approx(ref["apex_height"], abs=1e-8)


def test_batch_and_lanes_report_the_same_reasons():
    """A telescopic batch runs in the SIMD lanes; it must end stances as single calls do."""
    d = np.array([0.0, 100.0, 300.0, 800.0, 1500.0] * 8)
    runners = [damped_slip(float(x)) for x in d]
    batch = leglab.step(runners, 1.0, 5.0)
    for k, runner in enumerate(runners):
        one = leglab.step(runner, 1.0, 5.0)
        assert batch.liftoff[k] == one.liftoff
        assert batch.apex_height[k] == one.apex_height
    assert set(batch.liftoff[d > 0].tolist()) == {LiftoffReason.FORCE}
    assert set(batch.liftoff[d == 0].tolist()) == {LiftoffReason.LENGTH}


def test_table_with_zero_force_short_of_its_rest_length():
    """A force table that is slack over its last 5 cm: the foot leaves at 0.95 m.

    The monotone cubic through zero data is zero right of the knot at 0.95 m and
    positive left of it, so the reference may end its stance at that length (SciPy's
    event search would stop on the zero force of the slack landing).
    """
    L = np.linspace(0.6, 1.0, 41)
    F = np.where(L < 0.95 - 1e-9, 20e3 * (0.95 - L), 0.0)
    runner = leglab.SpringMass(leglab.Tabulated(L, F), 80.0, math.radians(68))
    leg = runner.leg
    assert leg.force(0.9499) > 0 and leg.force(0.9501) == 0
    ref = unilateral_step(lambda length, dL: float(leg._force(np.asarray(length))), mass=80.0,
                          angle=math.radians(68), l_td=1.0, l_lo=0.95, apex_height=1.0, speed=5.0,
                          unload=False)
    r = leglab.step(runner, 1.0, 5.0)
    assert r.status is StepStatus.OK and r.liftoff is LiftoffReason.FORCE
    assert r.apex_height == pytest.approx(ref["apex_height"], abs=1e-8)
    assert r.stance_time == pytest.approx(ref["stance_time"], abs=1e-9)


def test_failed_step_has_no_liftoff():
    r = leglab.step(damped_slip(300.0), 1.0, 0.5)  # far too slow: falls back
    assert r.status.failed and r.liftoff is LiftoffReason.NONE
