"""Apex return map and fixed points against an independent SciPy reference and the seed."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import leglab
from reference import reference_for, reference_map

G = 9.81


def cheetah(alpha_deg, preload=0.0, k10=500.0):
    leg = leglab.Pantograph.from_k10(k10, rest_length=0.16, nu2=0.5, d14=0.1, preload=preload)
    return leglab.SpringMass(leg, 0.5, math.radians(alpha_deg))


@pytest.mark.parametrize("preload, alpha, y_star", [(0.0, 65.0, 0.1473), (0.02, 70.0, 0.1531),
                                                    (0.05, 78.0, 0.1589), (0.10, 80.0, 0.1716)])
def test_fixed_points_find_seed_fig_2_14_steady_states(preload, alpha, y_star):
    """Seed Fig. 2.14: the printed steady states are stable fixed points at E(y0 = L0, vx0 = 1.5)."""
    runner = cheetah(alpha, preload)
    fp = leglab.fixed_points(runner, runner.energy(0.16, 1.5))
    assert fp.defined
    stable = fp.stable
    assert len(stable) == 1
    assert stable[0].apex_height == pytest.approx(y_star, rel=5e-4)
    for p in fp:  # each is a fixed point to the requested tolerance
        assert abs(leglab.step(runner, p.apex_height, p.speed, rtol=1e-12, atol=1e-14).apex_height
                   - p.apex_height) < 1e-11


@pytest.mark.parametrize("alpha, k, speed", [(68.0, 20e3, 5.0), (66.0, 15e3, 4.5), (70.0, 30e3, 6.0)])
def test_slip_fixed_points_and_multipliers_match_scipy(alpha, k, speed):
    runner = leglab.SpringMass(leglab.Telescopic(1.0, k), 80.0, math.radians(alpha))
    energy = float(runner.energy(1.0, speed))
    fp = leglab.fixed_points(runner, energy, samples=60)
    assert len(fp) >= 1
    P = reference_map(runner, energy)
    for p in fp:
        y_ref = brentq(lambda y: P(y) - y, p.apex_height - 2e-3, p.apex_height + 2e-3, xtol=1e-14)
        h = 1e-5
        slope_ref = (P(y_ref + h) - P(y_ref - h)) / (2 * h)  # truncation ~h², roundoff ~1e-13/h
        assert p.apex_height == pytest.approx(y_ref, abs=1e-11)
        assert p.multiplier == pytest.approx(slope_ref, abs=1e-6)
        assert p.multiplier_error < 1e-4


def test_apex_map_domain_and_statuses():
    runner = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(68))
    energy = float(runner.energy(1.0, 5.0))
    lo, hi = runner.touchdown_height, energy / (80.0 * G)
    m = leglab.apex_map(runner, [lo - 0.01, 1.0, hi + 0.01], energy)
    assert m.domain == pytest.approx((lo, hi))
    assert np.isnan(m.next_apex_height[[0, 2]]).all()
    assert m.status[0] == leglab.StepStatus.APEX_BELOW_TOUCHDOWN
    direct = leglab.step(runner, 1.0, math.sqrt(2 * (energy / 80.0 - G)), rtol=1e-12, atol=1e-14)
    assert m.next_apex_height[1] == direct.apex_height


def test_undefined_map_is_told_apart_from_no_fixed_point():
    soft = leglab.SpringMass(leglab.Telescopic(1.0, 500.0), 80.0, math.radians(68))
    fp = leglab.fixed_points(soft, float(soft.energy(1.0, 1.0)), samples=20)
    assert not fp.defined and len(fp) == 0
    # defined but no fixed point: the map lies above the diagonal (seed Fig. 2.7-like)
    runner = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(72))
    fp = leglab.fixed_points(runner, float(runner.energy(1.0, 5.0)), samples=40)
    assert fp.defined and len(fp.stable) == 0


def test_fixed_points_bad_input():
    runner = cheetah(65.0)
    with pytest.raises(ValueError, match=r"energy must be > m·g·L_td·sin\(angle_of_attack\) = "):
        leglab.fixed_points(runner, 0.1)
    with pytest.raises(ValueError, match=r"samples must be an integer >= 3; got 2"):
        leglab.fixed_points(runner, 1.3, samples=2)
    with pytest.raises(ValueError, match=r"energy must be > 0 J"):
        leglab.apex_map(runner, 0.15, -1.0)


def test_seed_fig_2_6_the_human_scale_slip_at_its_own_parameters():
    """Seed Fig. 2.6 is the human-scale SLIP (E_sys 1784.8 J, α0 68°, 80 kg, 20 kN/m, L0 1 m)
    with fixed points near 0.95, 1.35 and 2 m.  leglab: the first two (0.9403 m stable,
    1.3377 m unstable); the map is undefined from 1.879 m up (the runner stops over its foot
    and falls back, a fall in docs/model.md §1), where the seed's third lies, and P(y) - y > 0
    from the second fixed point up to that band: no third crossing where the map is defined."""
    slip = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(68))
    fp = leglab.fixed_points(slip, 1784.8)
    (y1, l1), (y2, l2) = [(p.apex_height, p.multiplier) for p in fp]
    assert abs(y1 - 0.9403) < 1e-4 and fp[0].stable and abs(l1 + 0.1613) < 1e-3
    assert abs(y2 - 1.3377) < 1e-4 and not fp[1].stable and abs(l2 - 1.687) < 1e-3
    y = np.linspace(1.34, 2.27, 931)
    am = leglab.apex_map(slip, y, energy=1784.8)
    status = np.asarray(am.status)
    ok = status == leglab.StepStatus.OK
    assert set(status[~ok]) == {leglab.StepStatus.REVERSED}
    assert 1.87 < y[~ok].min() < 1.89 and y[ok].max() < y[~ok].min()
    assert np.all(np.asarray(am.next_apex_height)[ok] - y[ok] > 0)


def test_seed_section_4_2_minimal_speeds_of_the_preloaded_pantograph():
    """Seed §4.2: the energy-conservative pantograph (k10% 500 N/m) runs stably from 1.25 m/s
    without preload and, with its hopper's 2.15 % preload, from 1.1 m/s.  leglab: 1.24 m/s
    without preload over α0 40-89.5° (docs/validation.md); with the preload 0.76 m/s over all
    α0, but 1.04-1.12 m/s at the 73-74° its hopper runs at, where the seed's 1.1 lies.  At
    α0 74° the preloaded leg's stable fixed point at 1.04 m/s (y0 = L0) is checked on the
    SciPy reference (a fixed point, |λ| < 1), and at 1.02 m/s none of the fixed points is
    stable on the reference either."""
    runner = cheetah(74.0, preload=0.0215)
    for speed, stable in ((1.04, True), (1.02, False)):
        energy = float(runner.energy(0.16, speed))
        fp = leglab.fixed_points(runner, energy)
        P = reference_map(runner, energy)
        slopes = []
        for p in fp:
            y_ref = brentq(lambda y: P(y) - y, p.apex_height - 2e-3, p.apex_height + 2e-3, xtol=1e-14)
            assert abs(y_ref - p.apex_height) < 1e-8
            h = 1e-5
            slopes.append((P(y_ref + h) - P(y_ref - h)) / (2 * h))
        assert any(abs(s) < 1 for s in slopes) == stable, (speed, slopes)
    a = np.radians(np.arange(40.0, 89.75, 0.5))
    v = np.round(np.arange(0.9, 1.5, 0.02), 4)
    plain = leglab.stability_map(cheetah(65.0), {"angle_of_attack": a, "speed": v}, method="apex_map",
                                 apex_height=0.16, progress=False)
    lowest = plain.speed.values[(plain.stable == 1).any("angle_of_attack").values].min()
    assert abs(lowest - 1.25) <= 0.02  # (the seed's 1.25 m/s, within the grid's 0.02 m/s)


def test_seed_figs_2_7_and_2_8_no_fixed_point_and_a_fall_after_63_steps():
    """Seed Figs. 2.7 and 2.8: the pantograph (ν2 0.5, d14 0.1, its spring c = 9.6 kN/m, the
    caption's k_leg) at 72.5°, 0.5 kg, started at y0 = L0, vx0 = 1.5 m/s (E = 1.3473 J): the
    apex map never crosses the diagonal, and the runner passes the 25-step test but falls after
    63 steps.  The SciPy reference (written in tests/reference.py) runs the same 63 steps and
    falls at the 64th; its map lies above the diagonal across the domain."""
    leg = leglab.Pantograph(0.16, 0.5, 0.1, 9600.0)
    runner = leglab.SpringMass(leg, 0.5, math.radians(72.5))
    energy = float(runner.energy(0.16, 1.5))
    assert energy == pytest.approx(1.3473, abs=5e-5)  # (the caption's E_sys)
    assert len(leglab.fixed_points(runner, energy).points) == 0
    ran = leglab.steps_to_fall(runner, 0.16, 1.5, max_steps=100)
    assert ran.steps == 63
    y, v, ref_steps = 0.16, 1.5, 0
    while ref_steps < 100:
        r = reference_for(runner, y, v)
        if not r["ok"]:
            break
        y, v, ref_steps = r["apex_height"], r["speed"], ref_steps + 1
    assert ref_steps == 63
    P = reference_map(runner, energy)
    low = runner.touchdown_length * math.sin(runner.angle_of_attack)
    for y in np.linspace(low + 1e-4, 0.24, 9):
        assert P(y) - y > 0, y
