"""Ground profiles: ground height as a function of x."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import check_finite, check_positive

__all__ = ["Terrain"]


@dataclass(frozen=True, eq=False)
class Terrain:
    """Piecewise-linear ground height through knots ``(x, z)`` (m), constant beyond them.

    Steps are steep ramps of width ``edge`` (a profile must be a function of x).

    Examples
    --------
    >>> import leglab
    >>> ground = leglab.Terrain.steps([5.0, 10.0], [-0.015, 0.015])   # seed Table 3.3
    >>> float(ground.height(7.0)), float(ground.height(12.0))
    (-0.015, 0.0)
    """

    x: np.ndarray
    z: np.ndarray

    def __post_init__(self):
        x = np.atleast_1d(np.asarray(check_finite("x", self.x), dtype=float))
        h = np.atleast_1d(np.asarray(check_finite("z", self.z), dtype=float))
        if x.shape != h.shape or x.ndim != 1:
            raise ValueError(f"x and z must be 1-D and of equal length; got {x.shape} and {h.shape}")
        if x.size > 1 and np.any(np.diff(x) <= 0):
            k = int(np.flatnonzero(np.diff(x) <= 0)[0])
            raise ValueError(
                f"the terrain profile must be a function of x: x must be strictly increasing; got "
                f"x[{k}] = {x[k]:g} m, x[{k + 1}] = {x[k + 1]:g} m (model a step as a steep ramp)")
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "z", h)

    def __eq__(self, other):
        """Equal profiles are equal terrains (and hoppers on them equal hoppers)."""
        if not isinstance(other, Terrain):
            return NotImplemented
        return np.array_equal(self.x, other.x) and np.array_equal(self.z, other.z)

    def __hash__(self):
        return hash((self.x.tobytes(), self.z.tobytes()))

    @classmethod
    def flat(cls, height: float = 0.0) -> Terrain:
        return cls([0.0], [height])

    @classmethod
    def steps(cls, positions, rises, *, edge: float = 1e-4) -> Terrain:
        """Flat ground with steps: at each position the height changes by its rise (m)."""
        positions = np.asarray(check_finite("positions", positions), dtype=float)
        rises = np.asarray(check_finite("rises", rises), dtype=float)
        edge = check_positive("edge", edge, "m")
        if positions.shape != rises.shape:
            raise ValueError("positions and rises must have the same length")
        if positions.size > 1 and np.any(np.diff(positions) <= edge):
            raise ValueError(f"positions must increase by more than the edge width {edge:g} m")
        xs, hs, level = [], [], 0.0
        for p, r in zip(positions, rises):
            xs += [p, p + edge]
            hs += [level, level + r]
            level += r
        return cls(xs, hs)

    def height(self, x) -> np.ndarray:
        """Ground height (m) at x (m)."""
        return np.interp(x, self.x, self.z)

    @property
    def largest_rise(self) -> float:
        """The largest height difference over the profile (m)."""
        return float(np.ptp(self.z)) if self.z.size else 0.0

    def table(self) -> np.ndarray:
        return np.concatenate([self.x, self.z])
