"""An independent reference for the passive runner: SciPy ``solve_ivp`` with events.

Written from docs/model.md §1 directly, sharing nothing with leglab's engine but
the leg's NumPy force law: flight in closed form, stance by DOP853 at tight
tolerance with terminal events for lift-off, ground contact and reversal.
Used by the tests and as the baseline of ``benchmarks/step_speed.py``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp


def reference_step(force, *, mass, angle, l_td, l_lo, apex_height, speed, g=9.81,
                   rtol=1e-12, atol=1e-14, dense=False):
    """One apex-to-apex step; returns a dict (``ok`` False on any failure).

    ``force`` maps a leg length (m) to the axial force (N).  With ``dense``, the dict's
    ``stance`` is the stance's dense output (state relative to the foot at time t).
    """
    y_td = l_td * math.sin(angle)
    t_down = math.sqrt(2 * (apex_height - y_td) / g)
    s0 = [-l_td * math.cos(angle), y_td, speed, -g * t_down]

    def rhs(t, s):
        x, z, vx, vz = s
        L = math.hypot(x, z)
        a = force(L) / (mass * L)
        return [vx, vz, a * x, a * z - g]

    def liftoff(t, s):
        return math.hypot(s[0], s[1]) - l_lo
    liftoff.terminal = True
    liftoff.direction = 1

    def ground(t, s):
        return s[1]
    ground.terminal = True
    ground.direction = -1

    def reversal(t, s):
        return s[2]
    reversal.terminal = True
    reversal.direction = -1

    sol = solve_ivp(rhs, (0.0, 50 * math.sqrt(l_lo / g)), s0, method="DOP853", rtol=rtol,
                    atol=atol, events=(liftoff, ground, reversal), dense_output=dense)
    if sol.status != 1 or len(sol.t_events[0]) == 0:
        return {"ok": False}
    x, z, vx, vz = sol.y_events[0][0]
    if vz <= 0:
        return {"ok": False}
    t_up = vz / g
    return {
        "ok": True,
        "stance": sol.sol if dense else None,
        "apex_height": z + vz * vz / (2 * g),
        "speed": vx,
        "stance_time": sol.t_events[0][0],
        "flight_time": t_down + t_up,
        "liftoff_state": (x, z, vx, vz),
    }


def reference_for(runner, apex_height, speed, **kw):
    """:func:`reference_step` for a ``leglab.SpringMass`` (NumPy force law only)."""
    leg = runner.leg

    def force(L):
        return float(leg._force(np.asarray(L)))

    return reference_step(force, mass=runner.mass, angle=runner.angle_of_attack,
                          l_td=runner.touchdown_length, l_lo=runner.liftoff_length,
                          apex_height=apex_height, speed=speed, g=runner.gravity, **kw)


def reference_map(runner, energy, **kw):
    """The apex return map P(y) at fixed ``energy`` by :func:`reference_for` (NaN where the
    reference step fails); tolerances default to rtol 1e-13, atol 1e-15."""
    kw.setdefault("rtol", 1e-13)
    kw.setdefault("atol", 1e-15)

    def P(y):
        v = math.sqrt(2 * (energy / runner.mass - runner.gravity * y))
        r = reference_for(runner, y, v, **kw)
        return r["apex_height"] if r["ok"] else math.nan
    return P
