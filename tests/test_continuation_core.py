"""The continuation core (predictor-corrector, test functions, location) on maps whose
bifurcations are known in closed form: a fold of x' = x + p - x², a period doubling of a
multiplier -1/2 - p, and a Neimark-Sacker point of a rotation scaled by 0.8 + 0.4 p."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

import leglab
from toy_models import MapModel
from leglab.stability import continuation as c


class Analytic:
    """A two-dimensional map family P(z; p) with G = P - z, in the continuation's terms."""

    conservative = False
    period = 1
    parameter = "p"

    def __init__(self, P, dP):
        self.P, self.dP = P, dP  # map and its Jacobian (2 × 3: state columns, then p)

    def model_at(self, p):
        return None

    def evaluate(self, u):
        z, p = u[:2], u[2]
        J = self.dP(z, p)
        G = self.P(z, p) - z
        DG = J.copy()
        DG[:, :2] -= np.eye(2)
        return c._Eval(G, DG, J[:, :2], 0.0, np.array(u[:2], float))

    def multipliers(self, ev):
        return c._dense_spectrum(ev, False)

    def error(self, ev):
        return 0.0

    def gait(self, u, ev):
        mu, trivial = self.multipliers(ev)
        return SimpleNamespace(state=tuple(u), multipliers=mu)

    def ends(self, point):
        return None


def trace(family, u0, stop, step=0.02):
    arc = c._Arc(family, [1.0, 1.0, 1.0], [1.0, 1.0], 1e-12)
    ev0 = family.evaluate(np.asarray(u0, float))
    t0 = arc.tangent(np.asarray(u0, float), ev0)
    if t0[-1] * (stop - u0[-1]) < 0:
        t0 = -t0
    bounds = (min(u0[-1], stop), max(u0[-1], stop))
    return c._Tracer(family, arc, bounds, 400, step).run(np.asarray(u0, float), ev0, t0)


def test_fold_of_the_quadratic_map_at_zero():
    fold = Analytic(lambda z, p: np.array([z[0] + p - z[0] ** 2, 0.5 * z[1]]),
                    lambda z, p: np.array([[1 - 2 * z[0], 0.0, 1.0], [0.0, 0.5, 0.0]]))
    tr = trace(fold, [0.5, 0.0, 0.25], -1.0)
    kinds = [(b.kind, b.value) for b in tr.bifurcations]
    assert [k for k, _ in kinds] == ["fold"]
    assert abs(kinds[0][1]) <= 1e-10
    # past the fold the branch comes back on x = -sqrt(p), to the interval's end
    last = tr.points[-1]
    assert last["p"] == pytest.approx(0.25) and last["state"][0] == pytest.approx(-0.5, abs=1e-9)


def test_period_doubling_where_the_multiplier_is_minus_one():
    pd = Analytic(lambda z, p: np.array([(-0.5 - p) * z[0] + z[0] ** 3, 0.3 * z[1]]),
                  lambda z, p: np.array([[-0.5 - p + 3 * z[0] ** 2, 0.0, -z[0]],
                                         [0.0, 0.3, 0.0]]))
    tr = trace(pd, [0.0, 0.0, 0.0], 1.0)
    assert [b.kind for b in tr.bifurcations] == ["period_doubling"]
    assert abs(tr.bifurcations[0].value - 0.5) <= 1e-9


def test_neimark_sacker_where_the_complex_pair_leaves_the_unit_circle():
    theta = 0.7
    R = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    centre = np.array([0.3, -0.2])

    def P(z, p):
        return centre + (0.8 + 0.4 * p) * R @ (z - centre)

    def dP(z, p):
        return np.column_stack([(0.8 + 0.4 * p) * R, 0.4 * R @ (z - centre)])

    tr = trace(Analytic(P, dP), [0.3, -0.2, 0.0], 1.0)
    assert [b.kind for b in tr.bifurcations] == ["neimark_sacker"]
    b = tr.bifurcations[0]
    assert abs(b.value - 0.5) <= 1e-9
    mu = b.gait.multipliers
    np.testing.assert_allclose(np.abs(mu), 1.0, atol=1e-9)
    assert np.abs(np.angle(mu)).max() == pytest.approx(theta, abs=1e-12)


# --- the same bifurcations through leglab.continue_gait, on models --------------------------

def _pd_map(z, p):
    """x' = (-1/2 - p) x + x³ in z0 (a multiplier -1/2 - p: through -1 at p = 1/2, where the
    period-2 orbit ±sqrt(p - 1/2) is born), the other coordinates contracting."""
    out = 0.3 * z
    out[0] = (-0.5 - p) * z[0] + z[0] ** 3
    return out


def test_period_doubling_and_its_period_2_branch_on_a_model():
    model = MapModel(_pd_map, 2)
    gait = leglab.find_gait(model, z0=0.0, z1=0.0)
    branch = leglab.continue_gait(gait, model, "p", 1.0)
    (pd,) = branch.bifurcations
    assert pd.kind == "period_doubling" and abs(pd.value - 0.5) < 1e-7
    two = branch.points.where(branch.points.segment == 1, drop=True)
    assert two.sizes["point"] > 3 and set(two.period.values) == {2}
    p, x = two.p.values, two.z0.values
    np.testing.assert_allclose(np.abs(x), np.sqrt(p - 0.5), atol=1e-7)


def test_the_applied_jacobian_finds_the_same_doubling_in_forty_coordinates():
    """Past DENSE_LIMIT coordinates the Jacobian is applied (GMRES, ARPACK), never formed."""
    model = MapModel(_pd_map, 40)
    assert len(model.section) > c.DENSE_LIMIT
    gait = leglab.find_gait(model, **{f"z{i}": 0.0 for i in range(40)})
    branch = leglab.continue_gait(gait, model, "p", 1.0, multipliers=4)
    pd = branch.bifurcations[0]
    assert pd.kind == "period_doubling" and abs(pd.value - 0.5) < 1e-7
    assert branch.points.sizes["multiplier"] == 4 and "state" in branch.points
    one = branch.points.where(branch.points.segment == 0, drop=True)
    leading = one.multiplier_real.values[:, 0]
    np.testing.assert_allclose(np.abs(leading), np.abs(-0.5 - one.p.values), atol=1e-6)
    # the period-2 branch leaves along the -1 eigenvector, which ARPACK gives
    two = branch.points.where(branch.points.segment == 1, drop=True)
    assert two.sizes["point"] > 3
    x = two.state.sel(coordinate="z0").values
    np.testing.assert_allclose(np.abs(x), np.sqrt(two.p.values - 0.5), atol=1e-6)


def test_neimark_sacker_in_three_coordinates():
    """A complex pair 0.8 + 0.4 p (through the unit circle at p = 1/2) beside a real 0.5: the
    test function is the bialternate product Π_{i<j} (μ_i μ_j - 1)."""
    theta = 0.7
    R = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])

    def f(z, p):
        return np.r_[(0.8 + 0.4 * p) * R @ z[:2], 0.5 * z[2]]

    model = MapModel(f, 3)
    gait = leglab.find_gait(model, z0=0.0, z1=0.0, z2=0.0)
    branch = leglab.continue_gait(gait, model, "p", 1.0)
    (ns,) = branch.bifurcations
    assert ns.kind == "neimark_sacker" and abs(ns.value - 0.5) < 1e-7
    assert branch.stable.values[0] == 1 and branch.stable.values[-1] == 0


def _kept(z, p):
    """A map that keeps E = z0 (the energy): z1 relaxes to z0² with the multiplier z0 - 2p,
    through -1 at p = 3/4 on the level z0 = 1/2."""
    a, b = z
    return np.array([a, a * a + (b - a * a) * (a - 2.0 * p)])


def test_a_conservative_models_gaits_keep_their_energy_level():
    model = MapModel(_kept, 2, energy=lambda z: z[0])
    gait = leglab.find_gait(model, z0=0.5, z1=0.2)
    assert gait.converged and gait.trivial.sum() == 1
    branch = leglab.continue_gait(gait, model, "p", 1.0, switch_period_doubling=False)
    (pd,) = branch.bifurcations
    assert pd.kind == "period_doubling" and abs(pd.value - 0.75) < 1e-7
    np.testing.assert_allclose(branch.z0.values, 0.5, atol=1e-12)  # (held by the unfolding)
    np.testing.assert_allclose(branch.energy.values, 0.5, atol=1e-12)
    assert branch.attrs["held_energy"] == 0.5
    # along the energy instead: the gait z1 = z0² follows
    along = leglab.continue_gait(gait, model, "energy", 0.9, switch_period_doubling=False)
    np.testing.assert_allclose(along.z1.values, along.z0.values ** 2, atol=1e-9)
    np.testing.assert_allclose(along.energy.values, along.z0.values, atol=1e-12)
