"""Telescopic leg with a linear spring: the classic spring-mass (SLIP) leg."""

from __future__ import annotations

import dataclasses

from dataclasses import dataclass


from .._validate import check_positive
from ._base import AbstractLeg
from ._laws import TELESCOPIC

__all__ = ["Telescopic"]


@dataclass(frozen=True)
class Telescopic(AbstractLeg):
    """Massless telescopic leg with a linear spring, ``F = k (L0 - L)``.

    Parameters
    ----------
    rest_length : float
        Rest length L0 (m).
    stiffness : float
        Spring stiffness k (N/m).

    References
    ----------
    Seyfarth, Geyer, Günther & Blickhan (2002), "A movement criterion for
    running", J. Biomech. 35:649–655.

    Examples
    --------
    >>> import leglab
    >>> leg = leglab.Telescopic(rest_length=1.0, stiffness=20e3)
    >>> round(float(leg.force(0.9)), 9)
    2000.0
    """

    rest_length: float
    stiffness: float

    def __post_init__(self):
        object.__setattr__(self, "rest_length", check_positive("rest_length", self.rest_length, "m", scalar=True))
        object.__setattr__(self, "stiffness", check_positive("stiffness", self.stiffness, "N/m", scalar=True))

    @classmethod
    def example(cls) -> Telescopic:
        return cls(1.0, 20e3)

    def with_k10(self, k10: float) -> Telescopic:
        return dataclasses.replace(self, stiffness=float(k10))

    @classmethod
    def from_k10(cls, k10: float, *, rest_length: float) -> Telescopic:
        """A linear leg whose k10% equals ``k10`` (N/m): for this leg k10% is k."""
        return cls(rest_length=rest_length, stiffness=check_positive("k10", k10, "N/m", scalar=True))

    @property
    def min_length(self) -> float:
        return 0.0

    def _force(self, length):
        return self.stiffness * (self.rest_length - length)

    def _potential(self, length):
        return 0.5 * self.stiffness * (self.rest_length - length) ** 2

    def _law(self):
        return TELESCOPIC, {"rest_length": self.rest_length, "stiffness": self.stiffness}
