"""The continuation core (predictor-corrector, test functions, location) on maps whose
bifurcations are known in closed form: a fold of x' = x + p - x², a period doubling of a
multiplier -1/2 - p, and a Neimark-Sacker point of a rotation scaled by 0.8 + 0.4 p."""

import math

import numpy as np
import pytest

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
        return G, DG, J[:, :2], 0.0, float(u[0]), float(u[1])


def trace(family, u0, stop, step=0.02):
    arc = c._Arc(family, [1.0, 1.0, 1.0], [1.0, 1.0], 1e-12)
    ev0 = family.evaluate(np.asarray(u0, float))
    t0 = arc.tangent(ev0[1])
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
    assert last["p"] == pytest.approx(0.25) and last["y"] == pytest.approx(-0.5, abs=1e-9)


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
