"""The passive engine against closed forms, invariants, SciPy and published steady states."""

import math

import numba
import numpy as np
import pytest
from scipy.optimize import brentq

import leglab
from leglab import StepStatus
from reference import reference_for

G = 9.81


def slip(k=20e3, alpha_deg=68.0, **kw):
    """Seyfarth et al. 2002 reference set (human scale)."""
    return leglab.SpringMass(leglab.Telescopic(1.0, k), 80.0, math.radians(alpha_deg), **kw)


def cheetah(alpha_deg=65.0, k10=500.0, preload=0.0, **kw):
    """Seed Fig. 2.14 pantograph (Cheetah scale)."""
    leg = leglab.Pantograph.from_k10(k10, rest_length=0.16, nu2=0.5, d14=0.1, preload=preload)
    return leglab.SpringMass(leg, 0.5, math.radians(alpha_deg), **kw)


def apex_energy(runner, y, v):
    return runner.mass * (0.5 * v * v + runner.gravity * y)


CASES = [
    (slip(), 1.0, 5.0),
    (slip(k=15e3, alpha_deg=64.0), 0.98, 4.0),
    (slip(k=30e3, alpha_deg=72.0, touchdown_length=0.97), 1.02, 6.0),
    (cheetah(), 0.16, 1.5),
    (cheetah(alpha_deg=70.0, preload=0.02), 0.16, 1.5),
    (cheetah(alpha_deg=72.0, k10=1500.0, touchdown_length=0.96 * 0.16), 0.155, 1.0),
    (leglab.SpringMass(leglab.Pantograph.from_k10(800.0, rest_length=0.16, nu2=0.2, d14=0.3),
                       0.5, math.radians(60.0)), 0.16, 1.25),
]


@pytest.mark.parametrize("runner, y0, v0", CASES)
def test_step_matches_scipy_reference(runner, y0, v0):
    """Next apex within 1e-9 m (and speed within 1e-9 m/s) of DOP853 at rtol 1e-12."""
    ref = reference_for(runner, y0, v0)
    assert ref["ok"]
    r = leglab.step(runner, y0, v0)
    assert r.status is StepStatus.OK
    assert abs(r.apex_height - ref["apex_height"]) < 1e-9
    assert abs(r.speed - ref["speed"]) < 1e-9
    assert abs(r.stance_time - ref["stance_time"]) < 1e-9
    assert abs(r.flight_time - ref["flight_time"]) < 1e-9


def test_flight_closed_form():
    """Flight time and step length follow the ballistic closed form around the stance."""
    runner = slip()
    y0, v0 = 1.0, 5.0
    r = leglab.step(runner, y0, v0)
    ref = reference_for(runner, y0, v0)
    x_lo, z_lo, vx_lo, vz_lo = ref["liftoff_state"]
    t_down = math.sqrt(2 * (y0 - runner.touchdown_height) / G)
    assert r.flight_time == pytest.approx(t_down + vz_lo / G, abs=1e-10)
    expected_length = v0 * t_down + math.cos(runner.angle_of_attack) + x_lo + vx_lo * vz_lo / G
    assert r.step_length == pytest.approx(expected_length, abs=1e-9)


@pytest.mark.parametrize("runner, y0, v0", [CASES[0], CASES[3], CASES[4]])
def test_energy_conserved_over_50_steps(runner, y0, v0):
    e0 = apex_energy(runner, y0, v0)
    y, v = y0, v0
    for _ in range(50):
        r = leglab.step(runner, y, v)
        assert r.status is StepStatus.OK
        y, v = r.apex_height, r.speed
    assert abs(apex_energy(runner, y, v) - e0) / e0 <= 1e-9


def test_seyfarth_reference_runs_25_steps():
    """Seyfarth et al. 2002 (J. Biomech. 35:649, Fig. 2): the reference set is stable."""
    result = leglab.steps_to_fall(slip(), 1.0, 5.0, max_steps=25)
    assert result.steps == 25 and result.status is StepStatus.OK


def periodic_apex(runner, energy, lo, hi):
    """Apex height of a period-1 orbit in [lo, hi], by brentq on P(y) - y."""
    def excess(y):
        v = math.sqrt(2 * (energy / runner.mass - G * y))
        return leglab.step(runner, y, v, rtol=1e-12, atol=1e-14).apex_height - y
    return brentq(excess, lo, hi, xtol=1e-13)


# Seed Fig. 2.14 / docs/model.md §3: E from y0 = L0, vx0 = 1.5 m/s; (preload, alpha) -> printed (y*, vx*)
FIG_2_14 = [(0.0, 65.0, 0.1473, 1.581), (0.02, 70.0, 0.1531, 1.545),
            (0.05, 78.0, 0.1589, 1.505), (0.10, 80.0, 0.1716, 1.419)]


@pytest.mark.parametrize("preload, alpha, y_star, v_star", FIG_2_14)
def test_seed_fig_2_14_printed_states_are_periodic(preload, alpha, y_star, v_star):
    """From the printed apex state, one step returns to it to 4 significant digits."""
    r = leglab.step(cheetah(alpha_deg=alpha, preload=preload), y_star, v_star)
    assert r.apex_height == pytest.approx(y_star, rel=5e-4)
    assert r.speed == pytest.approx(v_star, rel=5e-4)


@pytest.mark.parametrize("preload, alpha, y_star, v_star", FIG_2_14)
def test_seed_fig_2_14_fixed_points(preload, alpha, y_star, v_star):
    """The period-1 orbit at E = E(y0 = L0, vx0 = 1.5 m/s) has the printed apex height.

    The printed speeds match for preloads 0 and 2 %; for 5 % and 10 % they imply
    an apex energy 0.13-0.16 % below 1.347 J (see docs/validation.md), so only
    the apex height is compared there.
    """
    runner = cheetah(alpha_deg=alpha, preload=preload)
    energy = apex_energy(runner, 0.16, 1.5)
    assert energy == pytest.approx(1.347, abs=1e-3)
    # bracket a sign change of P(y) - y on a grid over the map's domain
    ys = np.linspace(runner.touchdown_height + 1e-6, energy / (runner.mass * G) - 1e-6, 80)
    vs = np.sqrt(2 * (energy / runner.mass - G * ys))
    r = leglab.step([runner] * len(ys), ys, vs)
    d = np.where(r.status == 0, r.apex_height - ys, np.nan)
    roots = [periodic_apex(runner, energy, ys[k], ys[k + 1])
             for k in range(len(ys) - 1) if d[k] * d[k + 1] < 0]
    y = min(roots, key=lambda y: abs(y - y_star))
    assert y == pytest.approx(y_star, rel=5e-4)
    if preload <= 0.02:
        v = math.sqrt(2 * (energy / runner.mass - G * y))
        assert v == pytest.approx(v_star, rel=5e-4)


def test_batch_equals_single_calls():
    runners = [c[0] for c in CASES]
    ys = np.array([c[1] for c in CASES])
    vs = np.array([c[2] for c in CASES])
    batch = leglab.step(runners, ys, vs)
    for k, (runner, y, v) in enumerate(CASES):
        single = leglab.step(runner, y, v)
        assert batch.apex_height[k] == single.apex_height
        assert batch.status[k] == single.status
    fall = leglab.steps_to_fall(runners, ys, vs, max_steps=10)
    for k, (runner, y, v) in enumerate(CASES):
        single = leglab.steps_to_fall(runner, y, v, max_steps=10)
        assert fall.steps[k] == single.steps and fall.status[k] == single.status


def _mixed_runners(law, n, rng):
    """``n`` runners of one law (or of all, in turn) with start states that keep
    running and that fall in every way."""
    def telescopic(k, a):
        return leglab.SpringMass(leglab.Telescopic(1.0, 5e3 + 35e3 * k), 80.0, math.radians(50 + 30 * a))

    def pantograph(k, a):
        leg = leglab.Pantograph.from_k10(200 + 1800 * k, rest_length=0.16, nu2=0.5, d14=0.1, preload=0.02)
        return leglab.SpringMass(leg, 0.5, math.radians(55 + 30 * a))

    def power_law(k, a):
        leg = leglab.PowerLaw.from_k10(5e3 + 35e3 * k, rest_length=1.0, exponent=0.7 + 1.3 * a)
        return leglab.SpringMass(leg, 80.0, math.radians(55 + 25 * k))

    def damped(k, a):  # telescopic lanes with damping; lift-off where the force reaches zero
        leg = leglab.Damped(leglab.Telescopic(1.0, 5e3 + 35e3 * k), 1500.0 * a)
        return leglab.SpringMass(leg, 80.0, math.radians(55 + 25 * k))

    make = {"telescopic": [telescopic], "pantograph": [pantograph], "power_law": [power_law],
            "damped": [damped], "mixed": [telescopic, pantograph, power_law, damped]}[law]
    runners = [make[q % len(make)](*rng.random(2)) for q in range(n)]
    scale = np.array([r.leg.rest_length for r in runners])
    ys = np.maximum(scale * rng.uniform(0.9, 1.3, n), [r.touchdown_height for r in runners])
    vs = np.sqrt(scale) * rng.uniform(1.0, 8.0, n)
    return runners, ys, vs


@pytest.mark.parametrize("law", ["telescopic", "pantograph", "power_law", "damped", "mixed"])
def test_batch_equals_chained_single_steps(law):
    """Batches of one law run their points in SIMD lanes (``leglab.engine.batch``),
    mixed batches two at a time (``rk_step2``); a point takes its lane as soon as the
    lane's point ends.  Single steps run one stance alone (``integrate_stance``).
    Over runners that keep running and that fall in every way, all must give the
    same numbers, bit for bit."""
    rng = np.random.default_rng(7)
    n = 120
    runners, ys, vs = _mixed_runners(law, n, rng)
    fall = leglab.steps_to_fall(runners, ys, vs, max_steps=12)
    assert len(set(np.asarray(fall.status).tolist())) >= 3  # the mix really is mixed
    for k in range(n):
        y, v, steps = float(ys[k]), float(vs[k]), 0
        status = StepStatus.OK
        while steps < 12:
            if y < runners[k].touchdown_height or v <= 0.0:  # step() refuses such a start
                status = StepStatus.APEX_BELOW_TOUCHDOWN
                break
            r = leglab.step(runners[k], y, v)
            status = r.status
            if status is not StepStatus.OK:
                break
            y, v, steps = r.apex_height, r.speed, steps + 1
        assert (fall.steps[k], fall.status[k]) == (steps, status)
        assert (fall.apex_height[k], fall.speed[k]) == (y, v)
    one = leglab.step(runners, ys, vs)  # one step each: the same as the first step above
    for k in range(0, n, 7):
        single = leglab.step(runners[k], float(ys[k]), float(vs[k]))
        assert one.status[k] == single.status
        np.testing.assert_array_equal([one.apex_height[k], one.stance_time[k], one.step_length[k]],
                                      [single.apex_height, single.stance_time, single.step_length])


@pytest.mark.parametrize("leg", [leglab.Damped(leglab.Telescopic(1.0, 20e3), 300.0),
                                 leglab.TwoSegment(0.5, 0.5, knee_stiffness=800.0,
                                                   rest_angle=math.radians(165))])
def test_batch_of_identical_points(leg):
    """Identical points fill the lanes (or both of a pair) at once and end together.
    A version of the batch engine that bundled its arguments into named tuples hung
    on exactly this batch (three damped points, one thread), so it is kept as a case."""
    runner = leglab.SpringMass(leg, 80.0, math.radians(68))
    single = leglab.steps_to_fall(runner, 1.1, 6.0, max_steps=5)
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        batch = leglab.steps_to_fall(runner, np.full(3, 1.1), np.full(3, 6.0), max_steps=5)
    finally:
        numba.set_num_threads(before)
    assert np.all(batch.steps == single.steps) and np.all(batch.status == single.status)
    np.testing.assert_array_equal(batch.apex_height, np.full(3, single.apex_height))


def test_failure_statuses():
    soft = slip(k=500.0)
    assert leglab.step(soft, 1.0, 1.0).status is StepStatus.FELL_SLOWED
    assert leglab.step(slip(k=500.0, alpha_deg=50.0), 1.0, 5.0).status is StepStatus.FELL_OVERRAN
    # far too slow to vault over the leg: the runner stops before passing over the foot
    assert leglab.step(slip(alpha_deg=70.0), 1.0, 0.3).status is StepStatus.REVERSED
    # flat leg at high speed: lift-off while still falling
    r = leglab.step(soft, 1.0, 5.0)
    assert r.status is StepStatus.LIFTOFF_DOWNWARD and math.isnan(r.apex_height)
    fall = leglab.steps_to_fall(soft, 1.0, 5.0)
    assert fall.steps == 0 and fall.status.failed


def test_precompressed_landing_conserves_energy():
    runner = cheetah(alpha_deg=70.0, touchdown_length=0.96 * 0.16)
    assert runner.liftoff_length == runner.touchdown_length
    y, v = 0.155, 1.3
    e0 = apex_energy(runner, y, v)
    for _ in range(20):
        r = leglab.step(runner, y, v)
        assert r.status is StepStatus.OK
        y, v = r.apex_height, r.speed
    assert abs(apex_energy(runner, y, v) - e0) / e0 <= 1e-9


def test_generated_dop853_is_up_to_date():
    """The committed straight-line DOP853 is what tools/generate_dop853.py writes."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "tools" / "generate_dop853.py"
    spec = importlib.util.spec_from_file_location("generate_dop853", path)
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    assert gen.main(check=True) == 0


def test_interpolant_slope_is_its_derivative():
    """``dense_component_slope`` (used by the event root finder) against a central
    difference of ``dense_component`` on random interpolant coefficients."""
    from leglab.engine import dop853 as rk

    rng = np.random.default_rng(3)
    F, y = rng.normal(size=(rk.N_DENSE, 4)), rng.normal(size=4)
    for s in (0.0, 0.2, 0.5, 0.9, 1.0):
        for k in range(4):
            value, slope = rk.dense_component_slope(F, y, s, k)
            assert value == rk.dense_component(F, y, s, k)
            e = 1e-6
            central = (rk.dense_component(F, y, s + e, k) - rk.dense_component(F, y, s - e, k)) / (2 * e)
            assert slope == pytest.approx(central, rel=1e-8, abs=1e-8)


@pytest.mark.parametrize("which", ["LIFTOFF", "GROUND", "UNLOADED"])
def test_event_root_on_the_interpolant(which):
    """The event finder (Newton, the Illinois method as fallback; Illinois alone for the
    force) against SciPy's brentq on the same interpolant, over random steps: the leg
    reaching its lift-off length, the COM falling through the ground, and a damped
    leg's axial force falling to zero."""
    from leglab.engine import dop853 as rk
    from leglab.engine import driver
    from leglab.engine import stance as st
    from leglab.engine._layout import L_LO

    rng = np.random.default_rng(5)
    damping = 3000.0
    row = (slip().replace(leg=leglab.Damped(slip().leg, damping)) if which == "UNLOADED"
           else slip()).pack().copy()
    aux = np.zeros(1)
    checked = 0
    for _ in range(50):
        y_old = np.array([0.2, 0.9, 5.0, 1.0])
        F = 0.01 * rng.normal(size=(rk.N_DENSE, 4))
        if which == "LIFTOFF":  # x, z growing: the leg lengthens through L_LO
            F[0, :2] = [0.1 + 0.05 * rng.random(), 0.05 + 0.05 * rng.random()]

            def length(s):
                return math.hypot(rk.dense_component(F, y_old, s, 0), rk.dense_component(F, y_old, s, 1))
            row[L_LO] = length(0.0) + rng.uniform(0.1, 0.9) * (length(1.0) - length(0.0))

            def g(s):
                return length(s) - row[L_LO]
        elif which == "UNLOADED":  # extending fast near the rest length: F = k (L0 - L) - d dL/dt
            F[0, :2] = [0.1 + 0.05 * rng.random(), 0.05 + 0.05 * rng.random()]
            y_old[:] = [-0.1, 0.95, 1.0, 0.3]

            def g(s):
                x, z, vx, vz = (rk.dense_component(F, y_old, s, k) for k in range(4))
                L = math.hypot(x, z)
                return (20e3 * (1.0 - L) - damping * (x * vx + z * vz) / L) * L / 80.0
            if not g(0.0) * g(1.0) < 0:
                continue
        else:  # z falling through 0
            y_old[1] = 0.05
            F[0, 1] = -0.05 - 0.1 * rng.random()

            def g(s):
                return rk.dense_component(F, y_old, s, 1)
        g0, g1 = g(0.0), g(1.0)
        assert g0 * g1 < 0
        model = st.PassiveStance(row, aux)
        step = driver.Interpolant(F, y_old, 0.0, 1.0)
        if which == "UNLOADED":
            s_ours = driver.illinois(model, step, st.UNLOADED, 0.0, 1.0, g0, g1)
        else:
            s_ours = driver.locate(model, step, getattr(st, which), g0, g1)
        s_ref = brentq(g, 0.0, 1.0, xtol=1e-16)
        assert s_ours == pytest.approx(s_ref, abs=1e-14)
        assert abs(g(s_ours)) < 1e-15 * (1.0 if which != "UNLOADED" else 20e3 / 80.0)
        checked += 1
    assert checked >= 20


def test_model_functions_are_registered_by_the_stubs_arguments():
    """A model function for the driver must be one of its stubs, with the stub's arguments
    (numba's overload matches them by name); a mistake is an error when it is registered,
    not a typing failure deep in a compile."""
    from typing import NamedTuple

    from leglab.engine import driver

    class Toy(NamedTuple):
        p: np.ndarray

    with pytest.raises(ValueError, match="is not one of the driver's model functions"):
        driver.implements(print, Toy)
    with pytest.raises(TypeError, match=r"must take the arguments of rises: model, which"):
        @driver.implements(driver.rises, Toy)
        def _rises(model, index):
            return False
