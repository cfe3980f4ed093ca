"""An independent reference for the controlled hopper: its equations written directly
with SciPy ``solve_ivp`` (DOP853, rtol 1e-10, terminal events), flat ground, PID
energy control with the seed's gains.  Used by the tests and by
``benchmarks/hopper_speed.py``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp


def scipy_hopper(h, y0, v0, steps):
    """The controlled hopper on flat ground, from the model equations, with solve_ivp."""
    leg, g, m, L0 = h.leg, h.gravity, h.mass, h.leg.rest_length
    a0, l_td, l_ret, k, d = h.angle_of_attack, h.touchdown_length, h.retraction, h.rotational_stiffness, h.rotational_damping
    force = lambda L: float(leg._force(np.asarray(L)))  # noqa: E731
    pid_i, pid_prev, target = 0.0, None, m * (0.5 * v0**2 + g * y0)
    x, z, vx, vz, th, thd = 0.0, y0, v0, 0.0, a0, 0.0
    t_st, t_fl, first = None, None, True
    apexes = []
    for _ in range(steps):
        ta = vz / g
        ya = z + vz * ta - 0.5 * g * ta * ta
        energy = m * (0.5 * vx * vx + g * ya)
        apexes.append(ya)
        e = target - energy
        pid_i += e
        de = 0.0 if pid_prev is None else e - pid_prev
        pid_prev = e
        l_lo = min(max(l_td + 0.05 * e + 0.01 * pid_i + 0.05 * de, 0.9 * L0), L0)
        if t_st is None:  # first predictions as in leglab: the passive runner (SciPy's too)
            from reference import reference_for

            r = reference_for(h.passive(), y0, v0)
            t_st, t_fl = r["stance_time"], r["flight_time"]
        ts = 1e-12 if first else h.swing_fraction * t_fl

        def length(t):
            return l_td - l_ret * math.sin(math.pi * t / ts) if t < ts else l_td

        def cmd(t):
            return a0 + (math.pi - 2 * a0) * (1 - t / ts) if t < ts else a0

        def fl(t, s):
            L = length(t)
            return [s[1], (k * (cmd(t) - s[0]) - d * s[1]) / (h.leg_mass * L * L / 3)]

        x0, z0, vx0, vz0 = x, z, vx, vz

        def touch(t, s):
            return z0 + vz0 * t - 0.5 * g * t * t - length(t) * math.sin(s[0])
        touch.terminal, touch.direction = True, -1
        sol = solve_ivp(fl, (0, 2.0), [th, thd], method="DOP853", rtol=1e-10, atol=1e-12, events=touch)
        t1 = sol.t_events[0][0]
        th1 = sol.y_events[0][0][0]
        xc, zc = x0 + vx0 * t1, z0 + vz0 * t1 - 0.5 * g * t1 * t1
        foot = xc + length(t1) * math.cos(th1)
        flight = t1

        def cmd_st(t):
            return th1 + (math.pi - 2 * th1) * t / t_st if t < t_st else math.pi - th1

        def st(t, s):
            px, pz, ux, uz = s[:4]
            L2 = px * px + pz * pz
            L = math.sqrt(L2)
            F = force(L)
            thr = (pz * ux - px * uz) / L2
            M = k * (cmd_st(t) - math.atan2(pz, -px)) - d * thr
            return [ux, uz, (F * px / L + M * pz / L2) / m, (F * pz / L - M * px / L2) / m - g]

        def lo(t, s):
            return math.hypot(s[0], s[1]) - l_lo
        lo.terminal, lo.direction = True, 1
        sol = solve_ivp(st, (0, 2.0), [xc - foot, zc, vx0, vz0 - g * t1], method="DOP853", rtol=1e-10,
                        atol=1e-12, events=lo)
        px, pz, ux, uz = sol.y_events[0][0]
        t_st_now = sol.t_events[0][0]
        x, z, vx, vz = foot + px, pz, ux, uz
        th = math.atan2(pz, -px)
        thd = (pz * ux - px * uz) / (px * px + pz * pz)
        t_st = t_st_now
        if not first:
            t_fl = flight
        first = False
    return np.array(apexes)
