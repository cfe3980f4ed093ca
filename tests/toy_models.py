"""Models written as a user would write one: closed-form section maps behind the
:class:`leglab.Model` interface, no engine and no registered implementation, whose gaits,
bifurcations and basins are known in closed form."""

import numpy as np

from leglab.model import Quantity, SectionMap


class MapModel:
    """A :class:`leglab.Model` whose section map is a closed-form map ``f(z, p)`` (a model a
    user might write: no engine, no registered implementation)."""

    section_is_state = True

    def __init__(self, f, d, p=0.0, energy=None, names=None):
        self.f, self.d, self.p, self._energy, self.names = f, d, float(p), energy, names
        self.conservative = energy is not None
        self.section = (tuple(Quantity(f"z{i}", "1", f"coordinate {i}") for i in range(d)) if names is None
                        else tuple(Quantity(n, "1", n, 0.0, np.inf) for n in names))
        self.parameters = {"p": Quantity("p", "1", "the map's parameter", -5.0, 5.0)}

    def replace(self, **changes):
        return MapModel(self.f, self.d, changes.get("p", self.p), self._energy, self.names)

    def value(self, name):
        return self.p

    def energy(self, *z):
        return self._energy(np.array(z))

    def section_map(self, states, *, steps=1):
        s = np.array(states, float)
        for _ in range(steps):
            with np.errstate(all="ignore"):
                s = np.array([self.f(z, self.p) for z in s])
        return SectionMap(s, np.zeros(len(s), np.int8), np.full(len(s), steps))

    def __eq__(self, other):
        return isinstance(other, MapModel) and (self.f, self.d, self.p) == (other.f, other.d, other.p)

    def __hash__(self):
        return hash((self.d, self.p))
