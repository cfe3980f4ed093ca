"""Two-segment, power-law, tabulated and damped legs; swing-leg retraction."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import leglab
from leglab import StepStatus
from reference import reference_step

G = 9.81


# -- the two-segment leg ------------------------------------------------------------------

def equal_segments_closed_form(l, c, phi0, L):
    """Independent closed form for equal segments: L = 2 l sin(φ/2), dL/dφ = l cos(φ/2)."""
    phi = 2 * np.arcsin(L / (2 * l))
    return c * (phi0 - phi) / (l * np.cos(phi / 2))


def test_two_segment_force_matches_closed_form_and_potential():
    leg = leglab.TwoSegment(0.5, 0.5, knee_stiffness=800.0, rest_angle=math.radians(165))
    L = np.linspace(0.6, leg.rest_length, 40)
    np.testing.assert_allclose(leg.force(L), equal_segments_closed_form(0.5, 800.0, math.radians(165), L),
                               rtol=1e-12)
    h = 1e-7
    inner = L[1:-1]
    dV = (leg.potential_energy(inner + h) - leg.potential_energy(inner - h)) / (2 * h)
    np.testing.assert_allclose(leg.force(inner), -dV, rtol=1e-6)
    assert leg.force(leg.rest_length) == pytest.approx(0.0, abs=1e-9)


def test_unequal_segments_by_virtual_work():
    leg = leglab.TwoSegment(0.45, 0.55, knee_stiffness=600.0, rest_angle=math.radians(160))
    phi = np.linspace(math.radians(100), math.radians(159), 30)
    L = np.sqrt(0.45**2 + 0.55**2 - 2 * 0.45 * 0.55 * np.cos(phi))
    dL_dphi = 0.45 * 0.55 * np.sin(phi) / L
    np.testing.assert_allclose(leg.force(L), 600.0 * (math.radians(160) - phi) / dL_dphi, rtol=1e-11)
    np.testing.assert_allclose(leg.knee_angle(L), phi, rtol=1e-10)


def test_two_segment_sizing_and_k10():
    leg = leglab.TwoSegment.from_rest_length(0.16, math.radians(170), k10=500.0)
    assert leg.rest_length == pytest.approx(0.16, rel=1e-14)
    assert leg.k10 == pytest.approx(500.0, rel=1e-12)


def test_knee_full_flexion_is_an_event_not_nan():
    """Unequal segments: a far too soft knee folds to |l1 - l2|; the stance ends as LEG_LIMIT."""
    leg = leglab.TwoSegment(0.3, 0.7, knee_stiffness=5.0, rest_angle=math.radians(170))
    runner = leglab.SpringMass(leg, 80.0, math.radians(85))
    r = leglab.step(runner, leg.rest_length + 0.05, 1.0)
    assert r.status is StepStatus.LEG_LIMIT
    assert math.isnan(r.apex_height) and math.isfinite(r.stance_time)


# -- every conservative law conserves energy ------------------------------------------------

CONSERVATIVE = [
    leglab.Telescopic(1.0, 20e3),
    leglab.Pantograph.from_k10(20e3, rest_length=1.0, nu2=0.5, d14=0.1, preload=0.02),
    leglab.TwoSegment.from_rest_length(1.0, math.radians(170), k10=20e3),
    leglab.PowerLaw.from_k10(20e3, rest_length=1.0, exponent=1.5),
    leglab.PowerLaw.from_k10(20e3, rest_length=1.0, exponent=0.7),
    leglab.Tabulated.from_leg(leglab.PowerLaw.from_k10(20e3, rest_length=1.0, exponent=1.3), points=40),
]
# Laws that are not smooth cost the integrator its order: a degressive power law has an
# infinite stiffness at the rest length, a PCHIP table a jump in curvature at each knot.
# They conserve energy to the integration accuracy only: checked at rtol 1e-12, to 5e-9.
RTOL = [1e-10, 1e-10, 1e-10, 1e-10, 1e-12, 1e-12]
BOUND = [1e-9, 1e-9, 1e-9, 1e-9, 5e-9, 5e-9]


@pytest.mark.parametrize("leg, rtol, bound", list(zip(CONSERVATIVE, RTOL, BOUND)),
                         ids=lambda x: getattr(type(x), "__name__", ""))
def test_energy_conserved_for_every_conservative_law(leg, rtol, bound):
    runner = leglab.SpringMass(leg, 80.0, math.radians(66))
    y, v = 1.0, 5.0
    e0 = float(runner.energy(y, v))
    steps = 0
    for _ in range(20):
        r = leglab.step(runner, y, v, rtol=rtol, atol=rtol * 1e-2)
        if r.status is not StepStatus.OK:
            break
        y, v = r.apex_height, r.speed
        steps += 1
    assert steps >= 4  # the bound covers several stances (at 66°, 5 m/s some laws fall after 4)
    assert abs(float(runner.energy(y, v)) - e0) / e0 <= bound


@pytest.mark.parametrize("leg", CONSERVATIVE[1:4], ids=lambda leg: type(leg).__name__)
def test_new_laws_match_scipy_reference(leg):
    runner = leglab.SpringMass(leg, 80.0, math.radians(68))
    ref = reference_step(lambda L: float(leg._force(np.asarray(L))), mass=80.0, angle=runner.angle_of_attack,
                         l_td=1.0, l_lo=1.0, apex_height=1.0, speed=5.0)
    r = leglab.step(runner, 1.0, 5.0)
    assert ref["ok"] and r.status is StepStatus.OK
    assert abs(r.apex_height - ref["apex_height"]) < 1e-9


def test_tabulated_telescopic_reproduces_telescopic():
    """A measured table of a linear spring (PCHIP is exact on linear data) runs as the spring."""
    slip = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(68))
    table = slip.replace(leg=leglab.Tabulated.from_leg(slip.leg, points=30))
    a = leglab.steps_to_fall(slip, 1.0, 5.0)
    b = leglab.steps_to_fall(table, 1.0, 5.0)
    assert a.steps == b.steps == 25
    assert b.apex_height == pytest.approx(a.apex_height, abs=1e-12)
    alphas = np.radians([62.0, 66.0, 68.0, 70.0])
    ma = leglab.stability_map(slip, {"angle_of_attack": alphas}, speed=5.0)
    mb = leglab.stability_map(table, {"angle_of_attack": alphas}, speed=5.0)
    np.testing.assert_array_equal(ma["steps"].values, mb["steps"].values)
    # several tables in one batch each read their own slice of the shared table
    soft = slip.replace(leg=leglab.Tabulated.from_leg(leglab.Telescopic(1.0, 15e3), points=30))
    batch = leglab.step([table, soft], [1.0, 1.0], [5.0, 5.0])
    assert batch.apex_height[0] == leglab.step(table, 1.0, 5.0).apex_height
    assert batch.apex_height[1] == leglab.step(soft, 1.0, 5.0).apex_height


def test_power_law_exponent_one_is_telescopic():
    slip = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(68))
    power = slip.replace(leg=leglab.PowerLaw(1.0, 20e3, 1.0))
    assert leglab.step(power, 1.0, 5.0).apex_height == pytest.approx(leglab.step(slip, 1.0, 5.0).apex_height,
                                                                     abs=1e-13)
    L = np.linspace(0.7, 0.95, 20)
    assert np.all(np.diff(leglab.PowerLaw(1.0, 1e4, 2.0).force(L), 2) > 0)   # progressive
    assert np.all(np.diff(leglab.PowerLaw(1.0, 1e4, 0.5).force(L), 2) < 0)   # degressive


def test_damping_dissipates_and_zero_damping_is_elastic():
    slip = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(68))
    assert leglab.step(slip.replace(leg=leglab.Damped(slip.leg, 0.0)), 1.0, 5.0).apex_height == \
        leglab.step(slip, 1.0, 5.0).apex_height
    damped = slip.replace(leg=leglab.Damped(slip.leg, 100.0))
    r = leglab.step(damped, 1.0, 5.0)
    assert r.status is StepStatus.OK
    assert float(damped.energy(r.apex_height, r.speed)) < float(slip.energy(1.0, 5.0)) - 1.0
    ds = leglab.stability_map(damped, {"damping": np.array([0.0, 50.0, 100.0])}, speed=5.0, max_steps=3)
    energy = damped.energy(ds["final_apex_height"].values, ds["final_speed"].values)
    assert energy[0] > energy[1] > energy[2]


# -- swing-leg retraction ------------------------------------------------------------------

def test_retraction_lands_at_the_swept_angle():
    """A retracting leg's step equals the fixed-angle step at its landing angle
    α_R + ω t_down (the flight's closed form); a still leg is the fixed-angle runner."""
    alpha_r, omega, y0, v0 = math.radians(66), 0.4, 1.0, 5.0
    slip = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, alpha_r)
    moving = slip.replace(retraction_speed=omega)
    t_td = brentq(lambda t: y0 - 0.5 * G * t * t - math.sin(alpha_r + omega * t), 0.0, 0.45, xtol=1e-15)
    fixed = slip.replace(angle_of_attack=alpha_r + omega * t_td)
    r, ref = leglab.step(moving, y0, v0), leglab.step(fixed, y0, v0)
    assert r.status is StepStatus.OK and r.apex_height != leglab.step(slip, y0, v0).apex_height
    assert r.apex_height == pytest.approx(ref.apex_height, abs=1e-12)
    assert r.speed == pytest.approx(ref.speed, abs=1e-12)
    assert leglab.step(slip.replace(retraction_speed=0.0), y0, v0) == leglab.step(slip, y0, v0)


def test_retraction_landing_angle_against_independent_root():
    """Seyfarth, Geyer & Herr 2003: α(t) = α_R + ω_R t from apex; touchdown where the foot meets the ground."""
    alpha_r, omega, y0, v0 = math.radians(60), 2.0, 1.0, 5.0
    runner = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, alpha_r, retraction_speed=omega)
    t_td = brentq(lambda t: y0 - 0.5 * G * t * t - math.sin(alpha_r + omega * t), 0.0, 0.45, xtol=1e-15)
    landing = alpha_r + omega * t_td
    ref = reference_step(lambda L: 20e3 * (1.0 - L), mass=80.0, angle=landing, l_td=1.0, l_lo=1.0,
                         apex_height=y0, speed=v0)
    r = leglab.step(runner, y0, v0)
    assert r.status is StepStatus.OK
    assert abs(r.apex_height - ref["apex_height"]) < 1e-9
    traj = leglab.simulate(runner, y0, v0)
    s = traj.stance(0)
    # the foot lands where the swept leg points: x of the COM at touchdown (closed-form flight)
    # plus L cos(landing), with the COM at the leg's height L sin(landing)
    assert s.x[0] == pytest.approx(v0 * t_td, abs=1e-12)
    assert s.y[0] == pytest.approx(math.sin(landing), abs=1e-12)
    foot = v0 * t_td + math.cos(landing)
    rx, ry = s.x - foot, s.y
    np.testing.assert_allclose(np.hypot(rx, ry)[[0, -1]], [1.0, 1.0], atol=1e-12)
    assert math.atan2(ry[0], -rx[0]) == pytest.approx(landing, abs=1e-12)


def test_retraction_works_in_every_analysis():
    runner = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(60), retraction_speed=1.0)
    assert leglab.steps_to_fall(runner, 1.0, 5.0).steps == 25
    fp = leglab.fixed_points(runner, float(runner.energy(1.0, 5.0)), samples=40)
    assert len(fp.stable) == 1 and abs(fp.stable[0].multiplier) < 1
    ds = leglab.stability_map(runner, {"retraction_speed": np.array([0.0, 0.5, 1.0])}, speed=5.0)
    assert ds["steps"].values[2] == 25
    am = leglab.stability_map(runner, {"retraction_speed": np.array([0.5, 1.0])}, method="apex_map",
                              speed=5.0, samples=40)
    assert am["stable"].values.tolist() == [1, 1]


def test_retraction_past_vertical():
    runner = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(68), retraction_speed=20.0)
    with pytest.raises(ValueError, match=r"retraction_speed must be in \(0, [\d.]+\] rad/s for a start apex "
                                         r"of 1\.2 m: the leg sweeps past the vertical before touchdown; got 20"):
        leglab.step(runner, 1.2, 5.0)
    ds = leglab.stability_map(runner, {"apex_height": np.array([1.0, 1.2])}, speed=5.0)
    assert ds["status"].values[1] == StepStatus.LEG_PAST_VERTICAL


# -- published comparisons ----------------------------------------------------------------------

def test_segmented_leg_tolerates_wider_landing_angles_than_slip():
    """Rummel & Seyfarth 2008 (IJRR 27:919): at 5 m/s the spring-mass model tolerates about 2° of
    landing angle, an almost straight segmented leg about 17°.  Ours (steps-to-fall, 25 steps,
    k10% 5-50 kN/m, 80 kg, L0 = 1 m): SLIP 2-4°, knee at rest 170°: 15-20°."""
    from leglab.design import compare_designs

    designs = {"slip": leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, 1.2),
               "knee170": leglab.SpringMass(leglab.TwoSegment.from_rest_length(1.0, math.radians(170), k10=20e3),
                                            80.0, 1.2)}
    ds = compare_designs(designs, [5.0], alpha_deg=np.arange(55.0, 85.01, 0.5),
                         k10=np.linspace(5e3, 50e3, 19), apex_height=1.0)
    slip, knee = ds["stable_alpha_range"].sel(speed=5.0).values
    assert 1.0 <= slip <= 4.0
    assert 15.0 <= knee <= 20.0


# -- bad input ---------------------------------------------------------------------------------

@pytest.mark.parametrize("make, match", [
    (lambda: leglab.TwoSegment(0.5, 0.5, 100.0, 170.0), r"rest_angle must be in \(0, 3\.14159\) rad; got 170\.0 \(degrees\? use numpy\.radians\)"),
    (lambda: leglab.TwoSegment(0.5, 0.5, 100.0, math.pi), r"rest_angle must be in \(0, 3\.14159\) rad; got 3\.14159"),
    (lambda: leglab.TwoSegment(-0.5, 0.5, 100.0, 2.0), r"thigh_length must be > 0 m"),
    (lambda: leglab.TwoSegment(0.5, 0.5, 0.0, 2.0), r"knee_stiffness must be > 0 N·m/rad"),
    (lambda: leglab.PowerLaw(1.0, 1e4, 7.0), r"exponent must be in \(0, 5\]; got 7\.0"),
    (lambda: leglab.Tabulated([0.8, 0.9, 1.0], [2, 1, 0]), r"at least 4 points"),
    (lambda: leglab.Tabulated([0.7, 0.8, 0.8, 1.0], [3, 2, 1, 0]), r"strictly increasing"),
    (lambda: leglab.Tabulated([0.7, 0.8, 0.9, 1.0], [3, 1, 2, 0]), r"must not increase with leg length .* F\(0\.8 m\) = 1 N < F\(0\.9 m\) = 2 N"),
    (lambda: leglab.Tabulated([0.7, 0.8, 0.9, 1.0], [3, 2, 1, -1]), r"forces must be >= 0 N"),
    (lambda: leglab.Damped(leglab.Telescopic(1.0, 1.0), -1.0), r"damping must be in \[0, inf\) N·s/m"),
    (lambda: leglab.Damped(leglab.Damped(leglab.Telescopic(1.0, 1.0), 1.0), 1.0), r"leg must be an undamped"),
    (lambda: leglab.SpringMass(leglab.Telescopic(1.0, 1.0), 80.0, 1.2, retraction_speed=5e3), r"retraction_speed must be in \[-1000, 1000\] rad/s"),
])
def test_bad_input(make, match):
    with pytest.raises(ValueError, match=match):
        make()
