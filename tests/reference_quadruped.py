"""An independent reference for the bounding quadruped: the same hybrid model written from
docs/model.md §7 with SciPy's solve_ivp (DOP853, rtol 1e-12) for every phase, flights too,
and its events as solve_ivp events.  Shares no code with leglab.quadruped."""

import math

import numpy as np
from scipy.integrate import solve_ivp

CLEARANCE = 1e-6


def _hips(q, s):
    x, z, th = s[0], s[1], s[2]
    c, si = math.cos(th), math.sin(th)
    return ((x + q.front_distance * c, z + q.front_distance * si),
            (x - q.hind_distance * c, z - q.hind_distance * si))


def _hip_velocities(q, s):
    th, vx, vz, w = s[2], s[3], s[4], s[5]
    c, si = math.cos(th), math.sin(th)
    d_f, d_h = q.front_distance, -q.hind_distance
    return ((vx - d_f * w * si, vz + d_f * w * c), (vx - d_h * w * si, vz + d_h * w * c))


def _leg(q, end):
    return q.front_leg if end == 0 else q.hind_leg


def _angle(q, end, clock=0.0):
    """A flying leg's angle ``clock`` after the last apex (retracting at its speed)."""
    base, omega = ((q.front_angle, q.front_retraction_speed) if end == 0
                   else (q.hind_angle, q.hind_retraction_speed))
    return base + omega * clock


def _td_length(q, end):
    return q.front_touchdown_length if end == 0 else q.hind_touchdown_length


def _lo_length(q, end):
    return q.front_liftoff_length if end == 0 else q.hind_liftoff_length


def _foot_height(q, s, end, clock=0.0):
    return _hips(q, s)[end][1] - _td_length(q, end) * math.sin(_angle(q, end, clock))


def rhs(q, standing, feet):
    def f(t, s):
        fx = fz = moment = 0.0
        hips, vels = _hips(q, s), _hip_velocities(q, s)
        for end in standing:
            (hx, hz), (hvx, hvz) = hips[end], vels[end]
            rx = hx - feet[end]
            L = math.hypot(rx, hz)
            F = float(_leg(q, end)._force(np.asarray(L)))
            ax, az = F * rx / L, F * hz / L
            fx += ax
            fz += az
            moment += (hx - s[0]) * az - (hz - s[1]) * ax
        return [s[3], s[4], s[5], fx / q.mass, fz / q.mass - q.gravity, moment / q.pitch_inertia]
    return f


def _event(fun, direction):
    fun.terminal = True
    fun.direction = direction
    return fun


def reference_sections(q, start, steps, rtol=1e-12, atol=1e-14):
    """``steps`` apexes from ``start`` = (height, pitch, speed, pitch rate): a dict with
    ``count``, ``fell`` (a reason or None), ``apex`` (the last one reached) and ``phases``."""
    s = np.array([0.0, start[0], start[1], start[2], 0.0, start[3]])
    if min(_foot_height(q, s, 0), _foot_height(q, s, 1)) <= 0:
        return {"count": 0, "fell": "start", "apex": None, "phases": []}
    standing, feet = set(), {}
    armed = {0: True, 1: True}
    count, phases, apex = 0, [], tuple(start)
    clock = 0.0  # the time since the last apex, at the phase's start (the legs' retraction)
    scale = q.front_touchdown_length
    t_cap = 40 * math.sqrt(max(q.front_touchdown_length, q.hind_touchdown_length) / q.gravity)
    for _ in range(16 * steps + 16):
        phases.append({(): "flight", (1,): "H", (0,): "F", (0, 1): "HF"}[tuple(sorted(standing))])
        events, kinds = [], []
        flying = [e for e in (0, 1) if e not in standing]
        for end in flying:
            if not armed[end]:
                events.append(_event(lambda t, y, e=end, c=clock: _foot_height(q, y, e, c + t)
                                     - CLEARANCE * scale, 1))
                kinds.append(("arm", end))
            else:
                events.append(_event(lambda t, y, e=end, c=clock: _foot_height(q, y, e, c + t), -1))
                kinds.append(("touchdown", end))
        for end in standing:
            def length(t, y, e=end):
                hx, hz = _hips(q, y)[e]
                return math.hypot(hx - feet[e], hz) - _lo_length(q, e)

            def force(t, y, e=end):
                hx, hz = _hips(q, y)[e]
                return float(_leg(q, e)._force(np.asarray(math.hypot(hx - feet[e], hz))))
            events += [_event(length, 1), _event(force, -1)]
            kinds += [("liftoff", end), ("liftoff", end)]
        if not standing and s[4] > 0:
            events.append(_event(lambda t, y: y[4], -1))
            kinds.append(("apex", None))
        events.append(_event(lambda t, y: min(_hips(q, y)[0][1], _hips(q, y)[1][1], y[1]), -1))
        kinds.append(("ground", None))
        events.append(_event(lambda t, y: q.pitch_limit - abs(y[2]), -1))
        kinds.append(("pitch", None))
        sol = solve_ivp(rhs(q, standing, feet), (0.0, t_cap), s, method="DOP853", rtol=rtol,
                        atol=atol, events=events)
        hit = [(sol.t_events[k][0], k) for k in range(len(events)) if len(sol.t_events[k])]
        if not hit:
            return {"count": count, "fell": "timeout", "apex": apex, "phases": phases}
        t, k = min(hit)
        s = sol.y_events[k][0].copy()
        clock += t
        kind, end = kinds[k]
        if kind in ("ground", "pitch"):
            return {"count": count, "fell": kind, "apex": apex, "phases": phases}
        if kind == "arm":
            armed[end] = True
            phases.pop()
        elif kind == "touchdown":
            if _angle(q, end, clock) >= math.pi / 2:
                return {"count": count, "fell": "past_vertical", "apex": apex, "phases": phases}
            standing.add(end)
            hx = _hips(q, s)[end][0]
            feet[end] = hx + _td_length(q, end) * math.cos(_angle(q, end, clock))
        elif kind == "liftoff":
            standing.discard(end)
            armed[end] = _foot_height(q, s, end, clock) > CLEARANCE * scale
        elif kind == "apex":
            if s[3] <= 0:
                return {"count": count, "fell": "reversed", "apex": apex, "phases": phases}
            count += 1
            clock = 0.0
            apex = (s[1], s[2], s[3], s[5])
            s[0] = 0.0
            s[4] = 0.0
            if count == steps:
                return {"count": count, "fell": None, "apex": apex, "phases": phases}
            phases = []
            if min(_foot_height(q, s, 0), _foot_height(q, s, 1)) <= 0:  # (a leg that cannot be placed)
                return {"count": count, "fell": "start", "apex": apex, "phases": phases}
    return {"count": count, "fell": "phases", "apex": apex, "phases": phases}
