"""The robustness analyses and the gait search through the model interface alone, on models
whose answers are closed forms (tests/toy_models.py): a user's model gets them without a line
of its own."""

import math

import numpy as np
import pytest

import leglab
from toy_models import MapModel

STAR = np.array([1.0, 2.0])  # the gait: apex height 1, speed 2


def _contracting(a_height, a_speed):
    """x' = x* + diag(a) (x - x*) + |δ|² δ in the apex height: a gait at x* with multipliers
    a, whose basin in the apex height alone is |δ| < sqrt(1 - a_height) (the cubic's other
    fixed points, unstable)."""
    def f(x, p):
        d = x - STAR
        return STAR + np.array([a_height * d[0] + d[0] ** 3, a_speed * d[1]])
    return MapModel(f, 2, names=("apex_height", "speed"))


def test_gait_sensitivity_is_the_geometric_series_of_the_multipliers():
    a, b = 0.5, 0.3
    model = _contracting(a, b)
    gait = leglab.find_gait(model, 1.01, 2.01)
    assert gait.converged and gait.stable
    norms = leglab.gait_sensitivity(gait)
    # sqrt(Σ_{k≥1} a^{2k}) = a / sqrt(1 - a²), and likewise in the speed
    assert norms["ground_height"] == pytest.approx(a / math.sqrt(1 - a * a), rel=1e-6)
    assert norms["push"] == pytest.approx(b / math.sqrt(1 - b * b), rel=1e-6)


def test_recovery_steps_count_to_the_tolerance():
    """A push of 0.1 m/s decays as 0.5^k; within 1e-3 × max(|v|, 1) = 2e-3 from k = 6 on."""
    model = _contracting(0.5, 0.5)
    gait = leglab.find_gait(model, 1.0, 2.0)
    assert leglab.recovery_steps(gait, push=0.1, max_steps=60) == 6
    assert leglab.recovery_steps(gait, ground=-0.8, max_steps=60) == -1  # (beyond the basin: falls)


def test_basin_extent_is_the_cubics_unstable_fixed_point():
    model = _contracting(0.5, 0.5)
    gait = leglab.find_gait(model, 1.0, 2.0)
    extent = leglab.basin_extent(model, gait, max_steps=200, resolution=1e-5)
    edge = math.sqrt(0.5)
    assert extent.up == pytest.approx(edge, abs=2e-5) and extent.down == pytest.approx(edge, abs=2e-5)


def test_basin_of_a_model_reaches_its_period_2_orbit():
    """x' = (-1/2 - p) x + x³ at p = 0.8: the origin is unstable (multiplier -1.3) and the
    period-2 orbit ±sqrt(0.3) attracts the starts near it."""
    def f(z, p):
        return np.array([(-0.5 - p) * z[0] + z[0] ** 3, 0.3 * z[1]])

    model = MapModel(f, 2, p=0.8)
    ds = leglab.basin(model, axes={"z0": np.linspace(0.3, 0.8, 6), "z1": [0.0, 0.05]}, max_steps=200)
    assert (ds.outcome.values == 2).all()
    (index,) = np.unique(ds.gait_index.values)
    assert abs(abs(float(ds.gait_z0.values[index])) - math.sqrt(0.3)) < 1e-9
    assert ds.gait_stable.values[index] == 1


def test_gaits_finds_each_gait_of_a_model_once():
    """x' = x + p - x² (p = 1/4): gaits at x = ±1/2; the unstable one too (Newton finds it)."""
    def f(z, p):
        return np.array([z[0] + 0.25 - z[0] ** 2, 0.5 * z[1]])

    found = leglab.gaits(MapModel(f, 2), z0=(-0.8, 0.8), z1=0.0, points=9)
    assert [round(float(g.coordinates[0]), 9) for g in found] == [-0.5, 0.5]
    assert [g.stable for g in found] == [False, True]


def test_a_model_whose_section_is_not_its_state_is_refused_by_name():
    class Memory(MapModel):
        section_is_state = False

    model = Memory(lambda z, p: 0.5 * z, 2)
    with pytest.raises(ValueError, match="needs the implementation its package registers"):
        leglab.basin(model, axes={"z0": [0.1], "z1": [0.1]})


def test_a_gait_of_forty_coordinates_by_newton_krylov():
    """Past DENSE_LIMIT coordinates Newton's Jacobian is applied (Newton-Krylov), and the
    multipliers are the largest by ARPACK: here -1/2 - p = -0.7 and the contractions' 0.3."""
    from leglab.stability.gaits import DENSE_LIMIT

    def f(z, p):
        out = 0.3 * z
        out[0] = (-0.5 - p) * z[0] + z[0] ** 3
        return out

    model = MapModel(f, 40, p=0.2)
    assert len(model.section) > DENSE_LIMIT
    gait = leglab.find_gait(model, **{f"z{i}": 0.05 for i in range(40)})
    assert gait.converged and np.max(np.abs(gait.coordinates)) < 1e-9
    assert gait.multipliers[0] == pytest.approx(-0.7, abs=1e-6)
    assert abs(gait.multipliers[1]) == pytest.approx(0.3, abs=1e-6)


def test_rough_ground_of_a_model_is_its_section_map_over_moved_ground():
    """Ground at h under a section is the map from the apex height above it: on x' = x* +
    a (x - x*) (height only) a run over ground N(0, σ²) falls where the height leaves the
    basin edge sqrt(1 - a); with σ far below it, none falls, far above, most do, the MFPT
    from their counts."""
    model = _contracting(0.5, 0.5)
    gait = leglab.find_gait(model, 1.0, 2.0)
    calm = leglab.rough_ground(model, gait, sigma=0.01, trials=200, max_steps=50)
    assert calm.attrs["fall_fraction"] == 0.0 and calm.attrs["start_apex_height"] == 1.0
    wild = leglab.rough_ground(model, gait, sigma=0.6, trials=200, max_steps=50)
    assert wild.attrs["fall_fraction"] > 0.9 and 0 < wild.attrs["mfpt"] < 50
    with pytest.raises(ValueError, match="a number per coordinate"):
        leglab.rough_ground(model, (1.0,), sigma=0.1)


class TwoParameterMap(MapModel):
    """x' = (-1/2 - p - q) x + x³: a period doubling where p + q = 1/2."""

    def __init__(self, p=0.0, q=0.0):
        super().__init__(lambda z, p_: np.array([(-0.5 - p_[0] - p_[1]) * z[0] + z[0] ** 3, 0.3 * z[1]]), 2)
        self.p, self.q = float(p), float(q)
        self.parameters = {"p": leglab.Quantity("p", "1", "p", -5.0, 5.0),
                           "q": leglab.Quantity("q", "1", "q", -5.0, 5.0)}

    def replace(self, **changes):
        return TwoParameterMap(changes.get("p", self.p), changes.get("q", self.q))

    def value(self, name):
        return getattr(self, name)

    def section_map(self, states, *, steps=1):
        s = np.array(states, float)
        for _ in range(steps):
            s = np.array([self.f(z, (self.p, self.q)) for z in s])
        return leglab.SectionMap(s, np.zeros(len(s), np.int8), np.full(len(s), steps))

    def __eq__(self, other):
        return isinstance(other, TwoParameterMap) and (self.p, self.q) == (other.p, other.q)

    def __hash__(self):
        return hash((self.p, self.q))


def test_the_stability_boundary_of_a_model_is_its_bifurcations_on_lines():
    """The period doubling of p + q = 1/2, located on lines of q across the box."""
    model = TwoParameterMap()
    ds = leglab.stability_boundary(model, {"p": (-0.5, 1.0), "q": (-0.4, 0.4)}, z0=0.0, z1=0.0)
    (k,) = np.flatnonzero(ds.kind.values == "period_doubling")
    p, q = ds.p.values[k], ds.q.values[k]
    ok = np.isfinite(p)
    assert ok.sum() >= 7
    np.testing.assert_allclose(p[ok] + q[ok], 0.5, atol=1e-7)


def test_a_gait_map_finds_each_points_gait_and_its_multipliers_in_closed_form():
    """x' = x*(p) + diag(p, 0.3)(x - x*(p)), x*(p) = (1 + p, 2): the gait at every p is x*(p),
    its multipliers p and 0.3, stable for |p| < 1."""
    def f(x, p):
        star = np.array([1.0 + p, 2.0])
        return star + np.array([p, 0.3]) * (x - star)

    model = MapModel(f, 2, names=("apex_height", "speed"))
    p = np.linspace(-1.5, 1.5, 13)
    ds = leglab.stability_map(model, {"p": p}, method="gait", apex_height=1.0, speed=2.5, progress=False)
    assert ds.attrs["method"] == "gait" and ds.attrs["option_period"] == 1
    isolated = np.abs(p - 1.0) > 1e-9  # (p = 1: every apex height is a fixed point)
    converged = (ds.converged.values == 1) & isolated
    assert converged[isolated].all()
    np.testing.assert_allclose(ds.gait_apex_height.values[converged], 1.0 + p[converged], atol=1e-9)
    np.testing.assert_allclose(ds.gait_speed.values[converged], 2.0, atol=1e-9)
    np.testing.assert_allclose(ds.spectral_radius.values[converged], np.maximum(np.abs(p), 0.3)[converged],
                               atol=1e-6)
    assert (ds.stable.values[converged] == (np.abs(p[converged]) < 1)).all()
    with pytest.raises(ValueError, match="period applies to method='gait'"):
        leglab.stability_map(model, {"p": p}, apex_height=1.0, speed=2.5, period=2)
