"""Continuation of gaits (leglab.continue_gait): every branch point is a gait, and the
bifurcations sit where independent root searches on the apex map put them."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import leglab
from leglab.stability import continuation

SLIP = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(68))
ENERGY = float(SLIP.energy(1.0, 5.0))  # Seyfarth et al. 2002: 5 m/s at y0 = L0
DAMPED = SLIP.replace(angle_of_attack=math.radians(70), leg=leglab.Damped(SLIP.leg, 20.0),
                      touchdown_length=0.97, liftoff_length=1.0)


@pytest.fixture(scope="module")
def slip_gait():
    return leglab.find_gait(SLIP, 0.94, float(SLIP.speed_at(0.94, ENERGY)))


@pytest.fixture(scope="module")
def up(slip_gait):
    return leglab.continue_gait(slip_gait, SLIP, "angle_of_attack", math.radians(80))


@pytest.fixture(scope="module")
def down(slip_gait):
    return leglab.continue_gait(slip_gait, SLIP, "angle_of_attack", math.radians(60))


def _P(angle, heights):
    """The fixed-energy apex map at another angle of attack (leglab.apex_map)."""
    return leglab.apex_map(SLIP.replace(angle_of_attack=angle), heights, ENERGY).next_apex_height


def test_period_doubling_where_the_multiplier_of_an_independent_search_is_minus_one(up):
    """Reference: Brent's method on α for λ(α) = -1, with the fixed point found by Brent's
    method on P(y) - y and λ by Richardson differences of P, all on leglab.apex_map."""
    pd = [b for b in up.bifurcations if b.kind == "period_doubling"]
    assert len(pd) == 1

    def lam(a):
        y = brentq(lambda y: _P(a, y)[0] - y, 0.935, 0.96, xtol=1e-14)
        d = [(_P(a, y + h)[0] - _P(a, y - h)[0]) / (2 * h) for h in (1e-4, 5e-5)]
        return (4 * d[1] - d[0]) / 3

    ref = brentq(lambda a: lam(a) + 1.0, math.radians(68.5), math.radians(69.2), xtol=1e-13)
    assert abs(pd[0].value - ref) <= 1e-8
    g = pd[0].gait
    assert g.multipliers[~g.trivial][0].real == pytest.approx(-1.0, abs=1e-6)
    assert g.multipliers[g.trivial][0].real == pytest.approx(1.0, abs=1e-6)


def test_fold_where_the_two_fixed_points_of_the_apex_map_meet(down):
    """At a fold, P(y) - y has a double root: within 1e-8 rad on one side it has two
    roots (its extreme crosses zero), on the other none."""
    folds = [b for b in down.bifurcations if b.kind == "fold"]
    assert len(folds) == 1
    a, y = folds[0].value, folds[0].gait.apex_height
    ys = np.linspace(y - 2e-3, y + 2e-3, 4001)
    below = _P(a - 1e-8, ys) - ys
    above = _P(a + 1e-8, ys) - ys
    assert np.nanmin(below) > 0 > np.nanmin(above)  # two roots at α > α_fold, none below
    assert folds[0].gait.multipliers[~folds[0].gait.trivial][0].real == pytest.approx(1.0, abs=1e-4)


def test_every_branch_point_is_a_gait_at_the_held_energy(up, down):
    for branch in (up, down):
        ds = branch.points.where(branch.points.segment == 0, drop=True)
        assert np.all(ds.residual <= 1e-11)
        np.testing.assert_allclose(ds.energy, ENERGY, rtol=1e-12)
        for i in np.linspace(0, ds.sizes["point"] - 1, 5).astype(int):
            runner = SLIP.replace(angle_of_attack=float(ds.angle_of_attack[i]))
            y, v = float(ds.apex_height[i]), float(ds.speed[i])
            nxt = leglab.step(runner, y, v)
            assert nxt.apex_height == pytest.approx(y, abs=1e-10)
            gait = leglab.find_gait(runner, y, v)
            lam = gait.multipliers[~gait.trivial][0].real
            assert float(ds.multiplier_real[i][ds.trivial[i] == 0][0]) == pytest.approx(lam, rel=1e-6, abs=1e-6)


def test_stability_changes_only_at_the_bifurcations(up, down):
    """Stable from the start (68°) to the fold at 66.3° (Seyfarth et al. 2002, Fig. 2A: the
    stable band at 20 kN/m, 5 m/s lies at 66-69°) and to the period doubling at 68.9°;
    unstable beyond either."""
    assert math.degrees(down.bifurcations[0].value) == pytest.approx(66.31, abs=0.01)
    assert math.degrees(up.bifurcations[0].value) == pytest.approx(68.85, abs=0.01)
    for branch in (up, down):
        ds = branch.points.where(branch.points.segment == 0, drop=True)
        at = int(np.flatnonzero(ds.label.values != "")[1])  # the bifurcation, after "start"
        assert np.all(ds.stable.values[:at] == 1) and np.all(ds.stable.values[at + 1:] == 0)


def test_period_two_branch_is_born_at_the_period_doubling(up):
    ds = up.points.where(up.points.segment == 1, drop=True)
    assert ds.sizes["point"] > 3 and np.all(ds.period == 2)
    pd = next(b.value for b in up.bifurcations if b.kind == "period_doubling")
    assert float(ds.angle_of_attack[0]) == pytest.approx(pd, abs=1e-4)
    for i in (1, ds.sizes["point"] // 2, ds.sizes["point"] - 1):
        runner = SLIP.replace(angle_of_attack=float(ds.angle_of_attack[i]))
        y, v = float(ds.apex_height[i]), float(ds.speed[i])
        one = leglab.step(runner, y, v)
        two = leglab.step(runner, one.apex_height, one.speed)
        assert two.apex_height == pytest.approx(y, abs=1e-9)
        assert abs(one.apex_height - y) > 1e-4  # a true period-2 gait: two apex heights
    assert "segment 1: touchdown_height" in up.points.attrs["ends"]  # its lower apex grazes


def test_damped_branch_in_the_damping(tmp_path):
    """A non-conservative runner: both multipliers non-trivial, every point a gait of the
    damped runner, and the branch saved and read back as NetCDF."""
    gait = leglab.find_gait(DAMPED, 0.9565, 5.0185)
    branch = leglab.continue_gait(gait, DAMPED, "damping", 5.0)
    ds = branch.points
    assert ds.attrs["ends"] == "segment 0: interval_end"
    assert float(ds.damping[-1]) == pytest.approx(5.0, abs=1e-12)
    assert np.all(ds.trivial == 0)
    for i in (ds.sizes["point"] // 2, ds.sizes["point"] - 1):
        runner = DAMPED.replace(leg=leglab.Damped(SLIP.leg, float(ds.damping[i])))
        nxt = leglab.step(runner, float(ds.apex_height[i]), float(ds.speed[i]))
        assert nxt.apex_height == pytest.approx(float(ds.apex_height[i]), abs=1e-10)
        assert nxt.speed == pytest.approx(float(ds.speed[i]), abs=1e-10)
    back = leglab.load(leglab.save(ds, tmp_path / "branch.nc"))
    np.testing.assert_array_equal(back.apex_height, ds.apex_height)
    assert list(back.label.values) == list(ds.label.values)


def test_ctrl_c_returns_the_branch_so_far(slip_gait, monkeypatch):
    calls = {"n": 0}
    original = continuation._Family.evaluate

    def interrupted(self, u):
        calls["n"] += 1
        if calls["n"] > 40:
            raise KeyboardInterrupt
        return original(self, u)

    monkeypatch.setattr(continuation._Family, "evaluate", interrupted)
    with pytest.warns(leglab.InterruptedSweepWarning, match="interrupted"):
        branch = leglab.continue_gait(slip_gait, SLIP, "angle_of_attack", math.radians(60))
    assert 1 < len(branch) < 25 and "interrupted" in branch.points.attrs["ends"]


@pytest.mark.parametrize("kwargs, match", [
    (dict(parameter="angle_of_atack", stop=1.0), "did you mean 'angle_of_attack'"),
    (dict(parameter="angle_of_attack", stop=2.0), r"stop = 2 is outside the valid range"),
    (dict(parameter="angle_of_attack", stop=math.radians(68)), "stop must differ"),
    (dict(parameter="damping", stop=10.0), "damping"),
    (dict(parameter="stiffness", stop=1e4, max_points=1), "max_points must be an integer >= 2"),
    (dict(parameter="stiffness", stop=1e4, step=0.9), r"step must be in \(0, 0.5\]"),
    (dict(parameter="stiffness", stop=1e4, turn_folds="yes"), "turn_folds must be True, False or None"),
])
def test_bad_input_is_refused_before_any_work(slip_gait, kwargs, match):
    with pytest.raises(ValueError, match=match):
        leglab.continue_gait(slip_gait, SLIP, **kwargs)


def test_energy_parameters_need_a_conservative_runner_and_a_converged_gait():
    gait = leglab.find_gait(DAMPED, 0.9565, 5.0185)
    with pytest.raises(ValueError, match="'energy' applies to conservative runners only"):
        leglab.continue_gait(gait, DAMPED, "energy", 2000.0)
    failed = leglab.find_gait(SLIP, 1.2, float(SLIP.speed_at(1.2, ENERGY)), max_iterations=1)
    assert not failed.converged
    with pytest.raises(ValueError, match="gait must be converged"):
        leglab.continue_gait(failed, SLIP, "stiffness", 1e4)


def _segments_distance(points, curve):
    """Distance from each point to a polyline (both (N, 2) arrays, grid-cell units)."""
    a, b = curve[:-1], curve[1:]
    ab = b - a
    out = np.full(len(points), np.inf)
    for p_i, p in enumerate(points):
        t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab),
                                                                   1e-300), 0, 1)
        out[p_i] = np.min(np.linalg.norm(a + t[:, None] * ab - p, axis=1))
    return out


def test_boundary_curves_bound_the_grid_maps_stable_region():
    """Seyfarth et al. 2002, Fig. 2A plane (α0 × k, 5 m/s at y0 = L0): the fold and
    period-doubling curves lie within one grid cell of every edge of the fixed-energy
    map's stable region, and every curve point within two cells of such an edge."""
    alpha = np.radians(np.linspace(50, 80, 31))
    k = np.linspace(5e3, 50e3, 31)
    boundary = leglab.stability_boundary(SLIP, {"angle_of_attack": (alpha[0], alpha[-1]),
                                                "stiffness": (k[0], k[-1])}, speed=5.0)
    assert sorted(boundary.kind.values) == ["fold", "period_doubling"]
    grid = leglab.stability_map(SLIP, {"angle_of_attack": alpha, "stiffness": k},
                                method="apex_map", speed=5.0, apex_height=1.0, samples=1000,
                                progress=False)
    stable = grid.stable.transpose("angle_of_attack", "stiffness").values == 1
    cell = np.array([alpha[1] - alpha[0], k[1] - k[0]])
    edges = []  # midpoints between neighbouring cells of different stability, in cells
    for i, j in zip(*np.nonzero(stable[:-1] != stable[1:])):
        edges.append((i + 0.5, j))
    for i, j in zip(*np.nonzero(stable[:, :-1] != stable[:, 1:])):
        edges.append((i, j + 0.5))
    edges = np.array(edges)
    assert len(edges) > 40
    curves = []
    for c in range(boundary.sizes["curve"]):
        xy = np.column_stack([(boundary.angle_of_attack[c] - alpha[0]) / cell[0],
                              (boundary.stiffness[c] - k[0]) / cell[1]])
        curves.append(xy[np.all(np.isfinite(xy), axis=1)])
    nearest = np.min([_segments_distance(edges, c) for c in curves], axis=0)
    assert np.max(nearest) <= 1.0
    for c in curves:
        inside = c[(c[:, 0] >= 1) & (c[:, 0] <= 29) & (c[:, 1] >= 1) & (c[:, 1] <= 29)]
        assert np.max([np.min(np.linalg.norm(edges - p, axis=1)) for p in inside]) <= 2.0


@pytest.mark.parametrize("sweep, kwargs, match", [
    ({"angle_of_attack": (1.0, 1.3)}, {"speed": 5.0}, "sweep must be a dict of two parameter ranges"),
    ({"angle_of_attack": (1.0, 1.3), "speed": (4.0, 6.0)}, {"speed": 5.0},
     "boundary parameters must be model parameters"),
    ({"angle_of_attack": (1.3, 1.0), "stiffness": (1e4, 3e4)}, {"speed": 5.0},
     "angle_of_attack must be a range"),
    ({"angle_of_attack": (1.25, 1.3), "stiffness": (1e4, 3e4)}, {"speed": 5.0},
     r"the runner's angle_of_attack = 1.18682 must lie inside the range"),
    ({"angle_of_attack": (1.0, 1.3), "stiffness": (1e4, 3e4)}, {}, "give energy"),
])
def test_boundary_bad_input(sweep, kwargs, match):
    with pytest.raises(ValueError, match=match):
        leglab.stability_boundary(SLIP, sweep, **kwargs)
