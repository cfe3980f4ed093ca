"""Nonlinear and measured force laws, and leg damping."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .._validate import check_finite, check_interval, check_positive
from ._base import AbstractLeg
from ._laws import DAMPING, POWER_LAW, TABULATED

__all__ = ["PowerLaw", "Tabulated", "Damped"]


@dataclass(frozen=True)
class PowerLaw(AbstractLeg):
    """Massless leg with a power-law spring, ``F = k (L0 - L)^p``.

    ``p > 1`` is progressive (stiffening), ``p < 1`` degressive, ``p = 1`` the
    telescopic leg.

    Parameters
    ----------
    rest_length : float
        Rest length L0 (m).
    stiffness : float
        Coefficient k (N/m^p).
    exponent : float
        Exponent p, in (0, 5].

    Examples
    --------
    >>> import leglab
    >>> leg = leglab.PowerLaw.from_k10(20e3, rest_length=1.0, exponent=1.5)
    >>> round(float(leg.force(0.9)))
    2000
    """

    rest_length: float
    stiffness: float
    exponent: float

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "rest_length", check_positive("rest_length", self.rest_length, "m", scalar=True))
        set_(self, "stiffness", check_positive("stiffness", self.stiffness, "N/m^p", scalar=True))
        set_(self, "exponent", check_interval("exponent", self.exponent, 0.0, 5.0, closed="right", scalar=True))

    @classmethod
    def example(cls) -> PowerLaw:
        return cls.from_k10(20e3, rest_length=1.0, exponent=1.5)

    def with_k10(self, k10: float) -> PowerLaw:
        return self.from_k10(k10, rest_length=self.rest_length, exponent=self.exponent)

    @classmethod
    def from_k10(cls, k10: float, *, rest_length: float, exponent: float) -> PowerLaw:
        """The power-law leg whose k10% equals ``k10`` (N/m)."""
        k10 = check_positive("k10", k10, "N/m", scalar=True)
        dl = 0.1 * check_positive("rest_length", rest_length, "m", scalar=True)
        return cls(rest_length, k10 * dl / dl**exponent, exponent)

    @property
    def min_length(self) -> float:
        return 0.0

    def _force(self, length):
        dl = self.rest_length - length  # odd continuation past the rest length, as in the engine
        return self.stiffness * np.sign(dl) * np.abs(dl) ** self.exponent

    def _potential(self, length):
        p = self.exponent
        return self.stiffness * np.abs(self.rest_length - length) ** (p + 1) / (p + 1)

    def _law(self):
        return POWER_LAW, {"rest_length": self.rest_length, "stiffness": self.stiffness,
                           "exponent": self.exponent}


@dataclass(frozen=True, eq=False)
class Tabulated(AbstractLeg):
    """A measured force–length curve, interpolated by a monotone cubic (PCHIP).

    The largest tabulated length is the rest length (the force there may be
    non-zero: a preload); the smallest is the leg's shortest length, and a
    stance that compresses the leg past it ends as a fall (``LEG_LIMIT``).

    Parameters
    ----------
    lengths : array_like
        Leg lengths (m), strictly increasing, at least 4.
    forces : array_like
        Axial forces (N) at those lengths, non-negative and non-increasing
        with length (a leg pushes harder the more it is compressed).

    Examples
    --------
    >>> import numpy as np, leglab
    >>> L = np.linspace(0.7, 1.0, 7)
    >>> leg = leglab.Tabulated(L, 20e3 * (1.0 - L))
    >>> round(float(leg.force(0.9)))
    2000
    """

    lengths: np.ndarray
    forces: np.ndarray
    _table: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        from scipy.interpolate import PchipInterpolator

        L = np.asarray(check_finite("lengths", self.lengths), dtype=float)
        F = np.asarray(check_finite("forces", self.forces), dtype=float)
        if L.ndim != 1 or L.size < 4:
            raise ValueError(f"lengths must be a 1-D table of at least 4 points; got shape {L.shape}")
        if F.shape != L.shape:
            raise ValueError(f"forces must match lengths point for point: shapes {F.shape} and {L.shape}")
        if L[0] <= 0 or np.any(np.diff(L) <= 0):
            raise ValueError("lengths must be positive and strictly increasing; got "
                             f"{L[:6].tolist()}{'...' if L.size > 6 else ''}")
        if np.any(F < 0):
            raise ValueError(f"forces must be >= 0 N (a leg only pushes); got min {F.min():g} N")
        rising = np.flatnonzero(np.diff(F) > 0)
        if rising.size:
            k = rising[0]
            raise ValueError(
                "forces must not increase with leg length (the table must be monotone); got "
                f"F({L[k]:.6g} m) = {F[k]:.6g} N < F({L[k + 1]:.6g} m) = {F[k + 1]:.6g} N")
        pchip = PchipInterpolator(L, F, extrapolate=True)
        object.__setattr__(self, "lengths", L)
        object.__setattr__(self, "forces", F)
        object.__setattr__(self, "_pchip", pchip)
        object.__setattr__(self, "_table", np.concatenate([L, pchip.c.ravel()]))

    @classmethod
    def from_leg(cls, leg: AbstractLeg, points: int = 50, compression: float = 0.5) -> Tabulated:
        """Tabulate another leg's force law over ``compression`` (fraction of L0)."""
        low = max(leg.min_length * 1.0001, (1 - compression) * leg.rest_length)
        L = np.linspace(low, leg.rest_length, points)
        return cls(L, leg.force(L))

    @property
    def rest_length(self) -> float:
        return float(self.lengths[-1])

    @property
    def min_length(self) -> float:
        return float(self.lengths[0])

    def _lengths(self, length):
        length = np.asarray(check_finite("length", length), dtype=float)
        if np.any(length < self.min_length) or np.any(length > self.rest_length * (1 + 1e-12)):
            raise ValueError(f"length must be in [{self.min_length:.6g}, {self.rest_length:.6g}] m "
                             f"for this table; got values in [{length.min():.6g}, {length.max():.6g}]")
        return length

    def _force(self, length):
        return self._pchip(length)

    def _potential(self, length):
        return self._pchip.antiderivative()(self.rest_length) - self._pchip.antiderivative()(length)

    def _law(self):
        # the aux start is filled in when the runner packs its tables
        return TABULATED, {"rest_length": self.rest_length, "aux_start": 0.0,
                           "knots": float(self.lengths.size)}

    def table(self):
        return self._table

    def __eq__(self, other):
        return (isinstance(other, Tabulated) and np.array_equal(self.lengths, other.lengths)
                and np.array_equal(self.forces, other.forces))

    __hash__ = None


@dataclass(frozen=True)
class Damped(AbstractLeg):
    """Any leg with linear damping along the leg: ``F = F_leg(L) - d·dL/dt``.

    The damper resists compression and extension alike, so the runner loses
    energy every stance (it is not conservative).

    Parameters
    ----------
    leg : AbstractLeg
        The elastic leg.
    damping : float
        Damping coefficient d (N·s/m), >= 0.
    """

    leg: AbstractLeg
    damping: float

    def __post_init__(self):
        if not isinstance(self.leg, AbstractLeg) or isinstance(self.leg, Damped):
            raise ValueError(f"leg must be an undamped leglab leg model; got {self.leg!r}")
        object.__setattr__(self, "damping", check_interval("damping", self.damping, 0.0, np.inf,
                                                           closed="left", unit="N·s/m", scalar=True))

    @property
    def rest_length(self) -> float:
        return self.leg.rest_length

    @property
    def min_length(self) -> float:
        return self.leg.min_length

    def _force(self, length):
        return self.leg._force(length)

    def _potential(self, length):
        return self.leg._potential(length)

    def _law(self):
        return self.leg._law()

    def _k10(self):
        return self.leg._k10()

    def table(self):
        return self.leg.table()

    def pack(self):
        row = self.leg.pack()
        row[DAMPING] = self.damping
        return row


def replace_leg(leg, **changes):
    """dataclasses.replace that looks through a damper."""
    if isinstance(leg, Damped):
        return Damped(dataclasses.replace(leg.leg, **changes), leg.damping)
    return dataclasses.replace(leg, **changes)
