"""Exact Jacobians of the apex map: the stance's variational equations with saltation.

The reference is SciPy's DOP853 at tight tolerance (``unilateral_step`` of test_contact.py,
written from the model, sharing nothing with leglab's engine), differentiated by central
differences at two step sizes and extrapolated (Richardson): its multipliers against
``find_gait``'s, which come from the variational equations (docs/model.md §3).
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq
from test_contact import G, unilateral_step
from test_legs import LEGS

import leglab
from leglab.legs._laws import leg_force_slopes

SLIP = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(70))


def scipy_map(runner, elastic, damping, y, v):
    """One apex-to-apex step of ``runner`` in SciPy; ``elastic(L)`` its leg's elastic force."""
    angle = runner.angle_of_attack
    if runner.retraction_speed:  # the swept leg lands where the foot meets the ground
        w, L = runner.retraction_speed, runner.touchdown_length
        t = brentq(lambda t: y - 0.5 * G * t * t - L * math.sin(angle + w * t), 0.0,
                   math.sqrt(2 * y / G), xtol=1e-16)
        angle += w * t
    r = unilateral_step(lambda L, dL: elastic(L) - damping * dL, mass=runner.mass, angle=angle,
                        l_td=runner.touchdown_length, l_lo=runner.liftoff_length, apex_height=y,
                        speed=v, rtol=1e-13)
    return np.array([r["apex_height"], r["speed"]])


def scipy_multipliers(runner, elastic, damping, y, v, h=1e-3):
    """Eigenvalues of the SciPy map's Jacobian: central differences at h, h/2 and h/4
    (relative to the rest length and the speed), extrapolated twice (error O(h⁶)); and the
    last extrapolation's error estimate."""
    def central(step):
        cols = []
        for k, scale in enumerate((runner.leg.rest_length, v)):
            e = np.zeros(2)
            e[k] = step * scale
            cols.append((scipy_map(runner, elastic, damping, y + e[0], v + e[1])
                         - scipy_map(runner, elastic, damping, y - e[0], v - e[1])) / (2 * e[k]))
        return np.column_stack(cols)

    c1, c2, c4 = central(h), central(h / 2), central(h / 4)
    r1, r2 = (4 * c2 - c1) / 3, (4 * c4 - c2) / 3
    J = r2 + (r2 - r1) / 15
    return np.sort_complex(np.linalg.eigvals(J)), float(np.max(np.abs(r2 - r1)) / 15)


def pantograph():
    leg = leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1)
    return leglab.SpringMass(leg, 0.5, math.radians(65)), 0.1473, 1.58


CASES = {
    # a damped leg kept running by a pre-compressed landing: two non-trivial multipliers
    "damped": (SLIP.replace(leg=leglab.Damped(SLIP.leg, 20.0), touchdown_length=0.97,
                            liftoff_length=1.0), 0.9565, 5.0186, 20.0),
    "retraction": (leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(60),
                                     retraction_speed=1.0), 0.96, 5.0, 0.0),
    "cheetah": (*pantograph(), 0.0),
    "two_segment": (leglab.SpringMass(leglab.TwoSegment.from_rest_length(1.0, math.radians(150),
                                                                         k10=20e3),
                                      80.0, math.radians(68)), 0.97, 5.0, 0.0),
}


STEPS = {"cheetah": 2e-4}  # its apex lies 2 mm above the touchdown height: smaller differences


@pytest.mark.parametrize("case", sorted(CASES))
def test_multipliers_equal_scipy_differences(case):
    runner, y, v, damping = CASES[case]
    leg = runner.leg.leg if damping else runner.leg
    elastic = lambda L: leg._force(np.asarray(L, dtype=float))  # (no range check: trial stages pass L0)
    gait = leglab.find_gait(runner, y, v)
    assert gait.converged and gait.residual <= 1e-12
    ref, ref_err = scipy_multipliers(runner, lambda L: float(elastic(L)), damping,
                                     gait.apex_height, gait.speed, h=STEPS.get(case, 1e-3))
    assert ref_err < 2e-9  # the reference resolves the multipliers
    ours = np.sort_complex(gait.multipliers)
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-8)
    assert gait.multiplier_error < 1e-8
    # the cross-check inside leglab: Richardson differences of its own map
    diff = leglab.find_gait(runner, y, v, jacobian="differences")
    np.testing.assert_allclose(np.sort_complex(diff.multipliers), ours, rtol=0,
                               atol=10 * diff.multiplier_error + 1e-9)


def test_conservative_gait_has_the_trivial_multiplier_one():
    runner, y, v, _ = CASES["cheetah"]
    gait = leglab.find_gait(runner, y, v)
    assert gait.multipliers[gait.trivial][0] == pytest.approx(1.0, abs=1e-9)


def test_newton_converges_quadratically_from_five_percent_off():
    runner, y, v, _ = CASES["damped"]
    gait = leglab.find_gait(runner, 1.05 * y, 0.95 * v)
    assert gait.converged and gait.residual <= 1e-12 and gait.iterations <= 8
    # the distance of each iterate to the gait: e_{k+1} <= C e_k², with C about 5 here
    iterates = [leglab.find_gait(runner, 1.05 * y, 0.95 * v, max_iterations=k)
                for k in range(1, gait.iterations)]
    e = [max(abs(g.apex_height - gait.apex_height), abs(g.speed - gait.speed)) for g in iterates]
    pairs = [(a, b) for a, b in zip(e, e[1:]) if a > 1e-7]
    assert len(pairs) >= 2
    for a, b in pairs:
        assert b <= 20.0 * a * a


def _slopes(leg, length, rate):
    row = leg.pack()
    table = leg.table()
    aux = np.zeros(1) if table is None else np.ascontiguousarray(table, dtype=float)
    return leg_force_slopes(np.ascontiguousarray(row), 0, aux, length, rate)


@settings(max_examples=150, deadline=None)
@given(leg=LEGS, frac=st.floats(0.05, 0.95), damping=st.floats(0.0, 1e3),
       rate=st.floats(-10.0, 10.0))
def test_force_slopes_equal_differences_of_the_python_force(leg, frac, damping, rate):
    """The closed-form slopes the variational equations use, against central differences of
    each leg's own NumPy ``force`` (written separately from the compiled laws)."""
    lo = leg.min_length
    length = lo + (leg.rest_length - lo) * frac
    h = 1e-6 * (leg.rest_length - lo)
    if isinstance(leg, leglab.Tabulated):  # a piecewise cubic: stay inside one piece
        knots = np.asarray(leg.lengths)
        k = np.searchsorted(knots, length)
        if k == 0 or k == len(knots):
            return
        h = min(h, 0.25 * min(length - knots[k - 1], knots[k] - length))
        if h <= 0:
            return
    damped = leglab.Damped(leg, damping)
    force, slope, rate_slope = _slopes(damped, length, rate)
    numeric = (4 * (leg.force(length + h / 2) - leg.force(length - h / 2)) / h
               - (leg.force(length + h) - leg.force(length - h)) / (2 * h)) / 3
    scale = abs(float(leg.force(lo + 0.5 * (leg.rest_length - lo)))) / (leg.rest_length - lo) + 1.0
    assert force == pytest.approx(float(leg.force(length)) - damping * rate, rel=1e-10, abs=1e-9 * scale)
    assert slope == pytest.approx(float(numeric), rel=1e-5, abs=1e-6 * scale)
    assert rate_slope == -damping


def test_unknown_jacobian_is_refused():
    with pytest.raises(ValueError, match="jacobian must be one of 'variational', 'differences'; got 'exact'"):
        leglab.find_gait(SLIP, 0.95, 5.0, jacobian="exact")
