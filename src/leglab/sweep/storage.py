"""Checkpoints of a sweep: a NetCDF file saved as blocks finish, resumed by a rerun."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np


class Checkpoint:
    """The sweep's partial result on disk.

    ``resume`` fills the result arrays from an existing checkpoint of the same sweep
    (its ``spec`` attribute must match) and returns the points done; ``due`` says
    when ``every`` seconds have passed since the last save; ``save`` writes
    atomically (:func:`leglab.io.save`).
    """

    def __init__(self, path, spec: str, every: float = 30.0):
        self.path = Path(path)
        self.spec = spec
        self.every = every
        self._last = time.perf_counter()

    def resume(self, result: dict, done_variable: str) -> np.ndarray | None:
        if not self.path.exists():
            return None
        from ..io import load

        previous = load(self.path)
        if previous.attrs.get("spec") != self.spec:
            raise ValueError(f"checkpoint {str(self.path)!r} holds a different sweep; "
                             "remove it or choose another path")
        for name in result:
            result[name][...] = previous[name].values
        values = previous[done_variable].values.ravel()
        return ~np.isnan(values) if values.dtype.kind == "f" else values != -1

    def due(self) -> bool:
        return time.perf_counter() - self._last > self.every

    def save(self, ds) -> None:
        from ..io import save

        save(ds, self.path)
        self._last = time.perf_counter()
