"""The leg contract: what every leg model offers the rest of leglab."""

from __future__ import annotations

import abc

import numpy as np

from .._validate import check_finite
from ._laws import pack_law

__all__ = ["AbstractLeg", "leg_classes"]

_CLASSES: list[type] = []


def leg_classes() -> tuple[type, ...]:
    """Every concrete leg class defined so far (leglab's and any other subclass of
    :class:`AbstractLeg`), in order of definition."""
    return tuple(_CLASSES)


class AbstractLeg(abc.ABC):
    """A massless compliant leg reduced to a virtual leg: force along the leg
    as a function of its length.

    Subclasses describe their geometry and force law once, in SI units, and
    pack it for the compiled engine with :meth:`pack`.
    """

    #: Rest length L0 (m): the leg is fully extended and unloaded (preload aside).
    rest_length: float

    #: The fields that maps, continuation and ``runner.replace`` may vary by name, with
    #: their unit and a long name: ``{"stiffness": ("N/m", "leg stiffness k")}``
    #: (:mod:`leglab.parameters` collects them; a name it knows already keeps its own
    #: description, and applies to this class too).
    FIELDS: dict[str, tuple[str, str]] = {}

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        _CLASSES.append(cls)

    @classmethod
    def example(cls) -> AbstractLeg:
        """A typical leg of this class at human scale (rest length 1 m, k10% about 20 kN/m):
        what ``leglab compile`` warms this law's kernels with."""
        raise NotImplementedError(f"{cls.__name__} gives no example leg")

    def with_k10(self, k10: float) -> AbstractLeg:
        """This leg with its stiffness scaled so that its k10% is ``k10`` (N/m), its geometry
        kept: what a sweep of ``k10`` builds."""
        raise NotImplementedError(f"a {type(self).__name__} leg has no k10% to set")

    @property
    @abc.abstractmethod
    def min_length(self) -> float:
        """Shortest geometrically possible virtual-leg length (m)."""

    @abc.abstractmethod
    def _force(self, length: np.ndarray) -> np.ndarray:
        """Force law on already validated lengths."""

    @abc.abstractmethod
    def _potential(self, length: np.ndarray) -> np.ndarray:
        """Stored energy relative to the rest length, on validated lengths."""

    @abc.abstractmethod
    def _law(self) -> tuple[int, dict[str, float]]:
        """The compiled law code and its parameters by name (``_laws.LAW_PARAMETERS``)."""

    # -- public, vectorised over leg length ---------------------------------
    def _lengths(self, length) -> np.ndarray:
        length = np.asarray(check_finite("length", length), dtype=float)
        if np.any(length <= self.min_length) or np.any(length > self.rest_length * (1 + 1e-12)):
            raise ValueError(
                f"length must be in ({self.min_length:.6g}, {self.rest_length:.6g}] m for this leg; "
                f"got values in [{length.min():.6g}, {length.max():.6g}]"
            )
        return length

    def force(self, length) -> np.ndarray:
        """Axial leg force (N) at the given virtual-leg length(s) (m)."""
        return self._force(self._lengths(length))

    def axial_force(self, length, length_rate=0.0) -> np.ndarray:
        """The axial force (N) that the engine integrates at these lengths (m) and length
        rates (m/s): the compiled law, damping included, and its smooth continuation a
        little past the valid range, as in a stance.

        :meth:`force` is the same law written in NumPy, elastic part only; the two are
        tested against each other.
        """
        from ._laws import axial_force

        table = self.table()
        return axial_force(self.pack(), np.zeros(1) if table is None else table,
                           check_finite("length", length), check_finite("length_rate", length_rate))

    def potential_energy(self, length) -> np.ndarray:
        """Elastic energy (J) stored at the given length(s), zero at the rest length."""
        return self._potential(self._lengths(length))

    @property
    def k10(self) -> float:
        """Reference stiffness at 10 % compression, ``F(0.9 L0) / (0.1 L0)`` (N/m).

        For preloaded legs the preload is left out, so that ``k10`` describes the
        spring and geometry alone (as in the seed, where k10% = 500 N/m fixes
        c_spring = 4843 N/m for every preload).  Computed at the first call (a leg is
        immutable): every hopper built on the leg asks for it.
        """
        value = self.__dict__.get("_k10_value")
        if value is None:
            value = float(self._k10())
            object.__setattr__(self, "_k10_value", value)
        return value

    def _k10(self) -> float:
        return float(self._force(np.array(0.9 * self.rest_length)) / (0.1 * self.rest_length))

    def table(self) -> np.ndarray | None:
        """Data the compiled law reads from the shared ``aux`` table (None: a closed form)."""
        return None

    def pack(self) -> np.ndarray:
        """The leg as a ``LEG_WIDTH`` float row for the compiled engine (a copy of the row
        packed at the first call: a leg is immutable, and every runner and hopper built on
        it packs it)."""
        row = self.__dict__.get("_packed")
        if row is None:
            kind, params = self._law()
            row = pack_law(kind, **params)
            object.__setattr__(self, "_packed", row)
        return row.copy()
