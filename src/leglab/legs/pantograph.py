"""Three-segment pantograph leg (EPFL Cheetah) reduced to a virtual leg."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import check_interval, check_positive
from ._base import AbstractLeg
from ._laws import PANTOGRAPH

__all__ = ["Pantograph"]


@dataclass(frozen=True)
class Pantograph(AbstractLeg):
    """Three-segment pantograph leg with a linear spring, as a virtual leg.

    Segments l1 (thigh), l2 (shank) and l3 (foot) with l1 ∥ l3, ``L0 = l1 + l2 + l3``,
    ``l2 = ν2 L0`` and ``l1 = l3 = (1 - ν2) L0 / 2``.  The spring spans the joint
    between the combined segment ``j = l1 + l3`` (attached at ``i = d14 L0`` from
    the joint) and the end of ``h = l2``.  With β the joint angle (π: extended):

    * virtual leg ``L(β) = sqrt(j² + h² - 2 j h cos β)``
    * spring ``d(β) = sqrt(i² + h² - 2 i h cos β)``, ``d0 = i + h``
    * force by virtual work ``F(L) = (L/d)(i/j) c_spring (d0 - d + d_pre)``

    Parameters
    ----------
    rest_length : float
        Virtual-leg rest length L0 (m).
    nu2 : float
        Shank fraction ν2 = l2 / L0, in (0, 1).
    d14 : float
        Spring attachment distance as a fraction of L0, in (0, 1 - ν2]
        (the attachment point must lie on the segment j).
    spring_stiffness : float
        Linear spring constant c_spring (N/m).
    preload : float, optional
        Spring preload as a fraction of the maximal spring length d0
        (``d_pre = preload * d0``), in [0, 1).  Default 0.

    References
    ----------
    The seed thesis, §2.2, eqs. 2.2.1–2.2.12 (stated in leglab's ``docs/model.md`` §2).

    Examples
    --------
    >>> import leglab
    >>> leg = leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1)
    >>> round(leg.spring_stiffness)
    4843
    """

    rest_length: float
    nu2: float
    d14: float
    spring_stiffness: float
    preload: float = 0.0

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "rest_length", check_positive("rest_length", self.rest_length, "m", scalar=True))
        set_(self, "nu2", check_interval("nu2", self.nu2, 0.0, 1.0, scalar=True))
        set_(self, "d14", check_interval(
            "d14", self.d14, 0.0, 1.0 - self.nu2, closed="right",
            hint="the spring attachment i = d14·L0 must lie on the segment j = (1 - nu2)·L0", scalar=True,
        ))
        set_(self, "spring_stiffness", check_positive("spring_stiffness", self.spring_stiffness, "N/m", scalar=True))
        set_(self, "preload", check_interval(
            "preload", self.preload, 0.0, 1.0, closed="left",
            hint="a fraction of the maximal spring length d0, e.g. 0.02 for 2 %", scalar=True,
        ))

    @classmethod
    def example(cls) -> Pantograph:
        return cls.from_k10(20e3, rest_length=1.0, nu2=0.5, d14=0.1, preload=0.02)

    def with_k10(self, k10: float) -> Pantograph:
        return self.from_k10(k10, rest_length=self.rest_length, nu2=self.nu2, d14=self.d14,
                             preload=self.preload)

    @classmethod
    def from_k10(cls, k10: float, *, rest_length: float, nu2: float, d14: float,
                 preload: float = 0.0) -> Pantograph:
        """The pantograph whose reference stiffness k10% equals ``k10`` (N/m).

        ``c_spring = k10 / (F(0.9 L0) / (0.1 L0))|_{c=1}`` (seed eq. 2.2.12); the preload
        does not enter the conversion.
        """
        k10 = check_positive("k10", k10, "N/m", scalar=True)
        unit = cls(rest_length, nu2, d14, 1.0)._k10()
        return cls(rest_length, nu2, d14, k10 / unit, preload)

    # -- geometry ---------------------------------------------------------
    @property
    def j(self) -> float:
        """Combined parallel segment l1 + l3 (m)."""
        return (1.0 - self.nu2) * self.rest_length

    @property
    def h(self) -> float:
        """Shank l2 (m)."""
        return self.nu2 * self.rest_length

    @property
    def i(self) -> float:
        """Spring attachment distance d14·L0 (m)."""
        return self.d14 * self.rest_length

    @property
    def max_spring_length(self) -> float:
        """Spring length d0 = i + h at full extension (m)."""
        return self.i + self.h

    @property
    def preload_length(self) -> float:
        """Initial spring compression d_pre = preload·d0 (m)."""
        return self.preload * self.max_spring_length

    @property
    def min_length(self) -> float:
        return abs(self.j - self.h)

    def knee_angle(self, length) -> np.ndarray:
        """Joint angle β (rad, π = fully extended) at virtual-leg length(s) (m)."""
        length = self._lengths(length)
        c = (self.j**2 + self.h**2 - length**2) / (2 * self.j * self.h)
        return np.arccos(np.clip(c, -1.0, 1.0))

    def spring_length(self, length) -> np.ndarray:
        """Spring length d (m) at virtual-leg length(s) (m)."""
        return self._spring_length(self._lengths(length))

    def _spring_length(self, length):
        ratio = self.i / self.j
        return np.sqrt(self.i**2 + self.h**2 - ratio * (self.j**2 + self.h**2 - length**2))

    def pantograph_angle(self, virtual_angle, length=None) -> np.ndarray:
        """Angle of the segment j from the ground (rad) for a virtual-leg angle (rad).

        The virtual leg and j differ by φ with ``sin φ = h sin β / L`` (seed
        eqs. 2.2.5–2.2.6); the hip motor must set ``virtual_angle + φ``.
        ``length`` defaults to the rest length (φ = 0 there).
        """
        length = self.rest_length if length is None else length
        beta = self.knee_angle(length)
        L = np.asarray(length, dtype=float)
        return np.asarray(virtual_angle, dtype=float) + np.arcsin(self.h * np.sin(beta) / L)

    # -- force law ----------------------------------------------------------
    def _force(self, length):
        d = self._spring_length(length)
        compression = self.max_spring_length - d + self.preload_length
        return (length / d) * (self.i / self.j) * self.spring_stiffness * compression

    def _potential(self, length):
        d = self._spring_length(length)
        dp = self.preload_length
        return 0.5 * self.spring_stiffness * ((self.max_spring_length - d + dp) ** 2 - dp**2)

    def _law(self):
        return PANTOGRAPH, {"rest_length": self.rest_length, "j": self.j, "h": self.h, "i": self.i,
                            "spring_stiffness": self.spring_stiffness, "d_pre": self.preload_length,
                            "d0": self.max_spring_length}

    def _k10(self) -> float:
        # the spring alone, without preload
        if self.preload == 0.0:
            return super()._k10()
        return Pantograph(self.rest_length, self.nu2, self.d14, self.spring_stiffness)._k10()
