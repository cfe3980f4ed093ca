"""The Illinois method's two rules, in one place for every event search of the engine.

The passive stance's events (:mod:`.stance`), the retracting leg's touchdown
(:mod:`.step`) and the controlled hopper's phase events (:mod:`leglab.control._kernels`)
each evaluate their own function and iterate with these (inlined) rules: a regula-falsi
guess kept inside the bracket, and a bracket update that halves the value kept at a
stale end (Dowell & Jarratt 1971), so that convergence stays superlinear.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, error_model="numpy", inline="always")
def illinois_guess(a, b, ga, gb):
    """The secant's root between the bracket ends, or the midpoint if it falls outside."""
    c = (a * gb - b * ga) / (gb - ga)
    return c if a < c < b else 0.5 * (a + b)


@njit(cache=True, error_model="numpy", inline="always")
def illinois_update(a, b, ga, gb, side, c, gc):
    """The bracket after evaluating ``gc`` at ``c``: ``(a, b, ga, gb, side)``, ``side``
    the end replaced last (-1 the right, 1 the left)."""
    if (gc > 0.0) == (gb > 0.0):
        b = c
        gb = gc
        if side == -1:
            ga *= 0.5
        side = -1
    else:
        a = c
        ga = gc
        if side == 1:
            gb *= 0.5
        side = 1
    return a, b, ga, gb, side
