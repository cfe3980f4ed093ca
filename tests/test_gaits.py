"""Periodic gaits of any runner (leglab.find_gait): conservative ones against the
fixed-energy apex map, damped ones against an independent SciPy reference."""

import math

import numpy as np
import pytest

import leglab
from test_contact import unilateral_step

CHEETAH = leglab.SpringMass(leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1),
                            0.5, math.radians(65))
SLIP = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(70))
# a damped leg kept running by a pre-compressed landing: it lands at 0.97 m and lifts off at
# its rest length (or where its force vanishes first), which feeds back the damper's loss
DAMPED = SLIP.replace(leg=leglab.Damped(SLIP.leg, 20.0), touchdown_length=0.97, liftoff_length=1.0)


def test_conservative_gait_equals_the_fixed_energy_apex_map():
    """Seed Fig. 2.14, p = 0, 65°, E from y0 = L0 and vx0 = 1.5 m/s: y* = 0.1473 m, vx =
    1.581 m/s.  One multiplier is the trivial 1 (energy), the other is fixed_points' λ at the
    gait's energy."""
    energy = float(CHEETAH.energy(0.16, 1.5))
    gait = leglab.find_gait(CHEETAH, 0.147, float(CHEETAH.speed_at(0.147, energy)))
    assert float(CHEETAH.energy(gait.apex_height, gait.speed)) == pytest.approx(energy, rel=1e-12)
    assert gait.converged and gait.residual <= 1e-12
    fp = leglab.fixed_points(CHEETAH, float(CHEETAH.energy(gait.apex_height, gait.speed)))
    star = min(fp, key=lambda p: abs(p.apex_height - gait.apex_height))
    assert gait.apex_height == pytest.approx(star.apex_height, abs=1e-10)
    assert gait.speed == pytest.approx(star.speed, abs=1e-9)
    assert gait.multipliers[gait.trivial][0] == pytest.approx(1.0, abs=1e-6)
    assert gait.multipliers[~gait.trivial][0].real == pytest.approx(star.multiplier, abs=1e-6)
    assert gait.stable  # the seed's printed values:
    assert (round(gait.apex_height, 4), round(gait.speed, 3)) == (0.1473, 1.581)


def test_damped_gait_repeats_in_an_independent_reference():
    """The gait's step, integrated by SciPy with unilateral contact (written in
    test_contact), returns to the gait's apex."""
    gait = leglab.find_gait(DAMPED, 0.94, 5.49)
    assert gait.converged and gait.residual <= 1e-12
    assert not DAMPED.conservative and not gait.trivial.any()
    ref = unilateral_step(lambda L, dL: 20e3 * (1.0 - L) - 20.0 * dL, mass=80.0,
                          angle=math.radians(70), l_td=0.97, l_lo=1.0,
                          apex_height=gait.apex_height, speed=gait.speed)
    assert ref["reason"] == "force"  # the damped leg unloads before its rest length
    assert ref["apex_height"] == pytest.approx(gait.apex_height, abs=1e-8)
    assert ref["speed"] == pytest.approx(gait.speed, abs=1e-8)


def test_damped_gait_multipliers_against_reference_differences():
    """Both multipliers against central differences of the SciPy reference map."""
    gait = leglab.find_gait(DAMPED, 0.94, 5.49)

    def ref_map(y, v):
        r = unilateral_step(lambda L, dL: 20e3 * (1.0 - L) - 20.0 * dL, mass=80.0,
                            angle=math.radians(70), l_td=0.97, l_lo=1.0, apex_height=y, speed=v)
        return np.array([r["apex_height"], r["speed"]])

    y, v, h = gait.apex_height, gait.speed, 1e-5
    J = np.column_stack([(ref_map(y + h, v) - ref_map(y - h, v)) / (2 * h),
                         (ref_map(y, v + h) - ref_map(y, v - h)) / (2 * h)])
    expected = np.sort_complex(np.linalg.eigvals(J).astype(complex))
    np.testing.assert_allclose(np.sort_complex(gait.multipliers), expected, atol=1e-5)
    # one multiplier just above 1: the energy balance of this gait is (slowly) unstable
    assert not gait.stable and max(abs(gait.multipliers)) > 1.0


@pytest.mark.parametrize("runner, guess", [(CHEETAH, (0.1473740, 1.5776762)),
                                           (DAMPED, (0.9565304, 5.0185290))])
def test_newton_converges_from_five_percent_off(runner, guess):
    """A conservative runner's gait is sought at the guess's energy: its guess moves along
    the gait's energy level; the damped runner's moves in both coordinates."""
    y, v = guess
    start = 1.03 * y
    speed = float(runner.speed_at(start, runner.energy(y, v))) if runner.conservative else 0.97 * v
    gait = leglab.find_gait(runner, start, speed)
    assert gait.converged and gait.iterations <= 8 and gait.residual <= 1e-12
    assert gait.apex_height == pytest.approx(y, abs=1e-6)


def test_gait_simulates_its_period():
    gait = leglab.find_gait(DAMPED, 0.94, 5.49)
    traj = gait.simulate(periods=2)
    assert traj.statuses == (leglab.StepStatus.OK,) * 2
    apexes = traj.y[np.r_[False, np.diff(np.sign(traj.vy)) < 0]]
    assert apexes[-1] == pytest.approx(gait.apex_height, abs=1e-6)


def test_no_gait_is_a_status_not_an_exception():
    """From this guess the damped runner's map has no fixed point within reach."""
    gait = leglab.find_gait(DAMPED, 1.2, 4.0, max_iterations=3)
    assert not gait.converged and gait.status in ("not_converged", "fell")
    assert not gait.stable


@pytest.mark.parametrize("kwargs, match", [
    (dict(apex_height=0.5, speed=5.0), r"apex_height must be >= the touchdown height"),
    (dict(apex_height=1.0, speed=0.3), r"first step .* falls \(REVERSED\)"),
    (dict(apex_height=1.0, speed=5.0, period=0), r"period must be an integer >= 1; got 0"),
    (dict(apex_height=1.0, speed=-5.0), r"speed must be > 0 m/s"),
])
def test_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        leglab.find_gait(SLIP, **kwargs)


def test_gaits_in_a_region_are_found_once_each():
    found = leglab.gaits(DAMPED, (0.92, 1.3), (3.0, 7.0), points=6)
    single = leglab.find_gait(DAMPED, 0.94, 5.49)
    assert len(found) >= 1 and all(g.converged for g in found)
    assert any(abs(g.apex_height - single.apex_height) < 1e-9 for g in found)
    pairs = [(a, b) for i, a in enumerate(found) for b in found[i + 1:]]
    assert all(abs(a.apex_height - b.apex_height) + abs(a.speed - b.speed) > 1e-7 for a, b in pairs)


def test_gaits_of_a_conservative_model_at_an_energy_are_its_fixed_points():
    """Newton from guesses on the energy level finds the fixed points that the apex map's
    bracketing finds at that energy (leglab.fixed_points, an independent algorithm)."""
    energy = 1784.8
    ref = leglab.fixed_points(SLIP, energy).points
    found = leglab.gaits(SLIP, (0.95, 2.2), energy=energy, points=16)
    assert ref and found and all(g.converged for g in found)
    assert all(abs(SLIP.energy(g.apex_height, g.speed) - energy) < 1e-6 * energy for g in found)
    for fp in ref:
        assert min(abs(g.apex_height - fp.apex_height) for g in found) < 1e-7, fp


@pytest.mark.parametrize("call, match", [
    (lambda: leglab.gaits(SLIP, (0.95, 1.05), (4.0, 6.0)), r"gaits of a conservative model needs energy="),
    (lambda: leglab.gaits(SLIP, (0.95, 1.05), (4.0, 6.0), energy=1784.8), r"give the speed's range or the "
                                                                          r"energy, not both"),
    (lambda: leglab.gaits(DAMPED, (0.95, 1.05), energy=1784.8), r"energy= applies to a conservative model"),
    (lambda: leglab.gaits(DAMPED, (1.0, 0.95), (4.0, 6.0)), r"apex_height must be a range \(low, "
                                                             r"high\) with low < high"),
    (lambda: leglab.gaits(DAMPED, (0.95, 1.0), (4.0, 6.0), points=0), r"points must be an integer"),
])
def test_gaits_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


@pytest.mark.parametrize("runner, guess", [(CHEETAH, (0.1500, 1.6)), (DAMPED, (0.94, 5.49))])
def test_compiled_and_python_newton_agree(runner, guess):
    """The compiled loop on the lanes and the Python loop take the same Newton steps (up to
    rounding of the 2 × 2 solve) and reach the same gait."""
    import importlib

    G = importlib.import_module("leglab.stability.gaits")  # the module, not leglab.gaits

    rows, aux = leglab.runner.pack_models([runner])
    y, v = guess
    if runner.conservative:
        v = float(runner.speed_at(y, runner.energy(0.1473, 1.581)))
    compiled = G._solve_compiled(rows[0], aux, y, v, 1, runner.conservative,
                                 G.lane_law(rows), 20)
    python = G._solve_python(runner, y, v, 1, runner.conservative, 20)
    assert compiled[6] == python[6] == "converged"
    assert compiled[0] == pytest.approx(python[0], abs=1e-12)
    assert compiled[1] == pytest.approx(python[1], abs=1e-12)
    np.testing.assert_allclose(compiled[2], python[2], atol=1e-8)
