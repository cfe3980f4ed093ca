"""Two-segment leg with a knee torsional spring (Rummel & Seyfarth 2008)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validate import check_finite, check_interval, check_positive
from ._base import AbstractLeg
from ._laws import TWO_SEGMENT

__all__ = ["TwoSegment"]


@dataclass(frozen=True)
class TwoSegment(AbstractLeg):
    """Thigh and shank joined by a knee with a linear torsional spring.

    With φ the inner knee angle (π: straight), the leg length is
    ``L(φ) = sqrt(l1² + l2² - 2 l1 l2 cos φ)``; the knee spring gives
    ``M = c (φ0 - φ)`` and, by virtual work, the axial leg force
    ``F = M / (dL/dφ)``, ``dL/dφ = l1 l2 sin φ / L``.  The leg's rest length
    is ``L(φ0)``: a knee at rest carries no force.  A nearly straight knee
    (φ0 close to π) makes the leg very stiff at first and softer as it bends.

    Parameters
    ----------
    thigh_length, shank_length : float
        Segment lengths l1, l2 (m).
    knee_stiffness : float
        Torsional spring stiffness c (N·m/rad).
    rest_angle : float
        Knee angle φ0 at rest (rad, in (0, π)).

    References
    ----------
    Rummel, J. & Seyfarth, A. (2008), "Stable running with segmented legs",
    Int. J. Robotics Research 27(8):919–934.

    Examples
    --------
    >>> import numpy as np, leglab
    >>> leg = leglab.TwoSegment(0.5, 0.5, knee_stiffness=500.0, rest_angle=np.radians(170))
    >>> round(leg.rest_length, 4)
    0.9962
    """

    thigh_length: float
    shank_length: float
    knee_stiffness: float
    rest_angle: float

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "thigh_length", check_positive("thigh_length", self.thigh_length, "m", scalar=True))
        set_(self, "shank_length", check_positive("shank_length", self.shank_length, "m", scalar=True))
        set_(self, "knee_stiffness", check_positive("knee_stiffness", self.knee_stiffness, "N·m/rad", scalar=True))
        angle = check_finite("rest_angle", self.rest_angle, scalar=True)
        hint = "degrees? use numpy.radians" if 3.2 < angle < 180 else ""
        set_(self, "rest_angle", check_interval("rest_angle", self.rest_angle, 0.0, math.pi, unit="rad",
                                                hint=hint or "π is a straight knee, which carries no force", scalar=True))

    @property
    def rest_length(self) -> float:
        return float(self._length(self.rest_angle))

    @property
    def min_length(self) -> float:
        """Length at full knee flexion, |l1 - l2| (m)."""
        return abs(self.thigh_length - self.shank_length)

    @property
    def max_length(self) -> float:
        """Length at full knee extension, l1 + l2 (m)."""
        return self.thigh_length + self.shank_length

    def _length(self, phi):
        a, b = self.thigh_length, self.shank_length
        return np.sqrt(a * a + b * b - 2 * a * b * np.cos(phi))

    def knee_angle(self, length) -> np.ndarray:
        """Inner knee angle φ (rad, π = straight) at leg length(s) (m)."""
        return self._phi(self._lengths(length))

    def _phi(self, length):
        a, b = self.thigh_length, self.shank_length
        return np.arccos(np.clip((a * a + b * b - length**2) / (2 * a * b), -1.0, 1.0))

    def knee_moment(self, length) -> np.ndarray:
        """Knee spring moment (N·m) at leg length(s) (m)."""
        return self.knee_stiffness * (self.rest_angle - self.knee_angle(length))

    def _force(self, length):
        a, b = self.thigh_length, self.shank_length
        phi = self._phi(length)
        return self.knee_stiffness * (self.rest_angle - phi) * length / (a * b * np.sin(phi))

    def _potential(self, length):
        return 0.5 * self.knee_stiffness * (self.rest_angle - self._phi(length)) ** 2

    def _law(self):
        return TWO_SEGMENT, {"rest_length": self.rest_length, "thigh": self.thigh_length,
                             "shank": self.shank_length, "knee_stiffness": self.knee_stiffness,
                             "rest_angle": self.rest_angle}

    @classmethod
    def example(cls) -> TwoSegment:
        return cls.from_rest_length(1.0, math.radians(165.0), k10=20e3)

    def with_k10(self, k10: float) -> TwoSegment:
        return self.from_k10(k10, thigh_length=self.thigh_length, shank_length=self.shank_length,
                             rest_angle=self.rest_angle)

    @classmethod
    def from_rest_length(cls, rest_length: float, rest_angle: float, *, k10: float) -> TwoSegment:
        """Equal segments sized so that the knee at ``rest_angle`` gives ``rest_length`` (m),
        with the knee spring that makes k10% equal ``k10`` (N/m)."""
        rest_length = check_positive("rest_length", rest_length, "m", scalar=True)
        rest_angle = check_interval("rest_angle", rest_angle, 0.0, math.pi, unit="rad", scalar=True)
        segment = rest_length / (2.0 * math.sin(rest_angle / 2.0))
        return cls.from_k10(k10, thigh_length=segment, shank_length=segment, rest_angle=rest_angle)

    @classmethod
    def from_k10(cls, k10: float, *, thigh_length: float, shank_length: float,
                 rest_angle: float) -> TwoSegment:
        """The two-segment leg whose k10% (``F(0.9 L0)/(0.1 L0)``) equals ``k10`` (N/m)."""
        k10 = check_positive("k10", k10, "N/m", scalar=True)
        unit = cls(thigh_length, shank_length, 1.0, rest_angle)
        if 0.9 * unit.rest_length <= unit.min_length:
            raise ValueError("k10 is undefined for this geometry: 10 % compression passes full flexion")
        return cls(thigh_length, shank_length, k10 / unit._k10(), rest_angle)
