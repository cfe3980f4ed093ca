"""Leg models against closed forms, finite differences and the seed's printed values."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import leglab


def pantograph_by_geometry(leg, beta):
    """Independent closed form: build L(β), d(β) from the joint angle, F by virtual work."""
    j, h, i = (1 - leg.nu2) * leg.rest_length, leg.nu2 * leg.rest_length, leg.d14 * leg.rest_length
    L = np.sqrt(j * j + h * h - 2 * j * h * np.cos(beta))
    d = np.sqrt(i * i + h * h - 2 * i * h * np.cos(beta))
    dL = j * h * np.sin(beta) / L  # dL/dβ
    dd = i * h * np.sin(beta) / d  # dd/dβ
    spring = leg.spring_stiffness * ((i + h) - d + leg.preload * (i + h))
    return L, d, spring * dd / dL


@pytest.mark.parametrize("nu2, d14, preload", [(0.5, 0.1, 0.0), (0.2, 0.3, 0.02), (0.6, 0.4, 0.1)])
def test_pantograph_force_matches_joint_angle_closed_form(nu2, d14, preload):
    leg = leglab.Pantograph(0.16, nu2, d14, 4000.0, preload)
    beta = np.linspace(0.6 * np.pi, 0.999 * np.pi, 50)
    L, d, F = pantograph_by_geometry(leg, beta)
    np.testing.assert_allclose(leg.force(L), F, rtol=1e-10)
    np.testing.assert_allclose(leg.spring_length(L), d, rtol=1e-12)
    np.testing.assert_allclose(leg.knee_angle(L), beta, rtol=1e-9)


@pytest.mark.parametrize("leg", [leglab.Telescopic(1.0, 20e3), leglab.Pantograph(0.16, 0.5, 0.1, 4843.0),
                                 leglab.Pantograph(0.16, 0.1, 0.2, 3000.0, preload=0.05)])
def test_force_is_minus_gradient_of_potential(leg):
    L = np.linspace(max(0.75 * leg.rest_length, 1.01 * leg.min_length), 0.999 * leg.rest_length, 40)
    h = 1e-6 * leg.rest_length
    dV = (leg.potential_energy(L + h) - leg.potential_energy(L - h)) / (2 * h)
    np.testing.assert_allclose(leg.force(L), -dV, rtol=1e-7)


def test_k10_conversion_printed_in_seed():
    """Seed §2.2.3 / Fig. 2.14 caption: k10% = 500 N/m ⇔ c_spring = 4843 N/m (ν2 0.5, d14 0.1)."""
    leg = leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1)
    assert leg.spring_stiffness == pytest.approx(4843, abs=0.5)
    assert leg.k10 == pytest.approx(500.0, rel=1e-12)
    assert leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1,
                                      preload=0.1).spring_stiffness == leg.spring_stiffness
    assert leglab.Telescopic.from_k10(700.0, rest_length=1.0).stiffness == 700.0


@pytest.mark.parametrize("fraction, preload", [(0.96, 0.0215), (0.90, 0.0515)])
def test_precompressed_landing_equals_preload(fraction, preload):
    """Seed §2.2.2: landing at L_td = 0.96 L0 (0.9 L0) acts as a preload of 2.15 % (5.15 %):
    the same leg force at touchdown.  The seed prints truncated values, hence 2e-4."""
    leg = leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1)
    f_td = float(leg.force(fraction * 0.16))
    unit = leglab.Pantograph(0.16, 0.5, 0.1, leg.spring_stiffness, preload=1e-3).force(0.16) / 1e-3
    assert f_td / float(unit) == pytest.approx(preload, abs=2e-4)


def test_preloaded_force_at_rest_length():
    leg = leglab.Pantograph(0.16, 0.5, 0.1, 4000.0, preload=0.02)
    d0 = leg.i + leg.h
    expected = (0.16 / d0) * (leg.i / leg.j) * 4000.0 * 0.02 * d0  # L = L0, d = d0
    assert float(leg.force(0.16)) == pytest.approx(expected, rel=1e-12)
    assert float(leg.potential_energy(0.16)) == 0.0


@pytest.mark.parametrize("nu2, shape", [(0.1, "progressive"), (0.2, "progressive"), (0.5, "degressive"),
                                        (0.6, "degressive")])
def test_force_length_shape(nu2, shape):
    """Seed Fig. 2.3 (c_spring 3 kN/m, d14 0.1): ν2 < 0.3 progressive, > 0.3 degressive."""
    leg = leglab.Pantograph(0.16, nu2, 0.1, 3000.0)
    L = np.linspace(max(0.7 * 0.16, 1.01 * leg.min_length), 0.99 * 0.16, 30)
    curvature = np.diff(leg.force(L), 2)  # d²F/dL² in the compression direction
    assert np.all(curvature > 0) if shape == "progressive" else np.all(curvature < 0)


def test_pantograph_angle_offset():
    leg = leglab.Pantograph(0.16, 0.5, 0.1, 4000.0)
    L = 0.9 * 0.16
    beta = float(leg.knee_angle(L))
    phi = float(leg.pantograph_angle(1.0, L)) - 1.0
    assert math.sin(phi) == pytest.approx(leg.h * math.sin(beta) / L, rel=1e-12)
    assert float(leg.pantograph_angle(1.0)) == pytest.approx(1.0, abs=1e-7)


@settings(max_examples=40, deadline=None)
@given(nu2=st.floats(0.05, 0.9), frac=st.floats(0.05, 1.0), c=st.floats(10.0, 1e5),
       p=st.floats(0.0, 0.2))
def test_pantograph_force_positive_and_vectorised(nu2, frac, c, p):
    leg = leglab.Pantograph(0.2, nu2, frac * (1 - nu2), c, p)
    L = np.linspace(max(leg.min_length * 1.01, 0.7 * 0.2), 0.2, 25)
    F = leg.force(L)
    assert F.shape == L.shape and np.all(F >= -1e-12 * c)
    np.testing.assert_array_equal(F, [float(leg.force(x)) for x in L])


LEGS = st.one_of(
    st.builds(leglab.Telescopic, st.floats(0.1, 2.0), st.floats(10.0, 1e5)),
    st.builds(lambda L0, nu2, frac, c, p: leglab.Pantograph(L0, nu2, frac * (1 - nu2), c, p),
              st.floats(0.1, 2.0), st.floats(0.05, 0.9), st.floats(0.05, 1.0), st.floats(10.0, 1e5),
              st.floats(0.0, 0.2)),
    st.builds(leglab.TwoSegment, st.floats(0.1, 1.0), st.floats(0.1, 1.0), st.floats(10.0, 1e4),
              st.floats(1.8, 3.1)),
    st.builds(leglab.PowerLaw, st.floats(0.1, 2.0), st.floats(10.0, 1e5), st.floats(0.3, 3.0)),
    st.builds(lambda n, p: leglab.Tabulated.from_leg(leglab.PowerLaw(1.0, 2e4, p), points=n),
              st.integers(4, 60), st.floats(0.5, 2.0)),
)


@settings(max_examples=50, deadline=None)
@given(leg=LEGS)
def test_a_leg_packs_once_and_hands_out_copies(leg):
    """A leg is packed at its first ``pack()`` and keeps the row (every runner and hopper built
    on it packs it): each call returns a copy equal to packing the law afresh, so a caller that
    writes its row (a batch sets slots per run) cannot change the leg's."""
    from leglab.legs._laws import pack_law

    first = leg.pack()
    kind, params = leg._law()
    np.testing.assert_array_equal(first, pack_law(kind, **params))
    first[:] = -1.0
    again = leg.pack()
    np.testing.assert_array_equal(again, pack_law(kind, **params))
    assert again is not leg.pack()
    # its k10 likewise, computed at the first call: the force at 0.9 L0 over 0.1 L0
    assert leg.k10 == leg._k10() == leg.k10


@settings(max_examples=200, deadline=None)
@given(leg=LEGS, frac=st.floats(0.0, 1.0), damping=st.floats(0.0, 1e3), rate=st.floats(-10.0, 10.0))
def test_compiled_force_equals_the_python_force_of_every_law(leg, frac, damping, rate):
    """The engine's compiled law (what stance integrates, and what simulate() reports)
    against each leg's NumPy ``force``, written separately, over its valid lengths."""
    lo = leg.min_length
    length = lo + (leg.rest_length - lo) * (0.02 + 0.98 * frac)
    expected = float(leg.force(length))
    scale = float(np.max(np.abs(leg.force(np.linspace(lo + 0.02 * (leg.rest_length - lo),
                                                      leg.rest_length, 5)))))
    assert float(leg.axial_force(length)) == pytest.approx(expected, rel=1e-11, abs=1e-12 * scale)
    damped = leglab.Damped(leg, damping)
    assert float(damped.axial_force(length, rate)) == pytest.approx(
        expected - damping * rate, rel=1e-11, abs=1e-12 * (scale + damping * 10))


def test_froude_numbers_the_seed_prints():
    """Seed §2.2.4: Fr = vx² / (g L0); cats trot near Fr = 1 (1.5 m/s on 0.23 m legs) and
    Fr = 1 is 1.25 m/s on the Cheetah's 0.16 m leg."""
    import numpy as np

    assert leglab.froude(1.25, 0.16) == pytest.approx(1.0, abs=0.005)
    assert leglab.froude(1.5, 0.23) == pytest.approx(1.0, abs=0.005)
    np.testing.assert_allclose(leglab.froude([1.0, 2.0], 0.5, gravity=10.0), [0.2, 0.8], rtol=1e-15)
    with pytest.raises(ValueError, match="leg_length must be > 0"):
        leglab.froude(1.0, 0.0)


def test_maps_and_gaits_carry_their_froude_number():
    """A swept speed gets a froude coordinate, a fixed one the fixed_froude attribute, a gait
    its froude property: vx² / (g L0) of the leg's rest length (a quadruped's legs' mean)."""
    import math

    import numpy as np

    leg = leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1)
    runner = leglab.SpringMass(leg, 0.5, math.radians(65))
    swept = leglab.stability_map(runner, {"angle_of_attack": np.radians([64.0, 66.0]), "speed": [1.0, 1.25]})
    np.testing.assert_allclose(swept.froude.values, np.array([1.0, 1.25]) ** 2 / (9.81 * 0.16), rtol=1e-14)
    fixed = leglab.stability_map(runner, {"angle_of_attack": np.radians([64.0, 66.0])}, speed=1.25)
    assert fixed.attrs["fixed_froude"] == pytest.approx(1.25 ** 2 / (9.81 * 0.16), rel=1e-14)
    by_length = leglab.stability_map(runner, {"rest_length": [0.15, 0.16]}, speed=1.25)
    assert "froude" not in by_length.coords and "fixed_froude" not in by_length.attrs
    gait = leglab.find_gait(runner, 0.1473, 1.581)
    assert gait.froude == pytest.approx(gait.speed ** 2 / (9.81 * 0.16), rel=1e-14)
    scout = leglab.scout_quadruped()
    bound = leglab.find_gait(scout, apex_height=0.366, speed=1.097, pitch=0.0, pitch_rate=-3.65)
    assert bound.froude == pytest.approx(bound.state["speed"] ** 2 / (9.81 * 0.323), rel=1e-14)
