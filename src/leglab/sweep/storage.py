"""Checkpoints of a sweep: a NetCDF file saved as blocks finish, resumed by a rerun."""

from __future__ import annotations

import hashlib
import time
from pathlib import Path

import numpy as np

from .._version import __version__
from ..io import lock, writable_file


def checksum(ds) -> str:
    """SHA-256 of a result's data variables (names, types, shapes and bytes), in name order."""
    digest = hashlib.sha256()
    for name in sorted(ds.data_vars):
        values = np.ascontiguousarray(ds[name].values)
        digest.update(f"{name}:{values.dtype.str}:{values.shape};".encode())
        digest.update(values.tobytes())
    return digest.hexdigest()


class Checkpoint:
    """The sweep's partial result on disk.

    ``resume`` fills the result arrays from an existing checkpoint of the same sweep
    (its ``spec`` attribute must match) and returns the points done; ``due`` says
    when ``every`` seconds have passed since the last save; ``save`` writes
    atomically (:func:`leglab.io.save`), with the leglab version and a checksum of the
    stored blocks, which ``resume`` checks: a checkpoint that is damaged, was edited, or
    was written by another version of leglab is refused with the reason, never resumed.
    The path is checked for writing when the checkpoint is made, before any work, and locked
    (``<path>.lock``) until :meth:`close`: a second run on the same checkpoint is refused.
    """

    def __init__(self, path, spec: str, every: float = 30.0):
        self.path = writable_file(path, "checkpoint")
        self._lock = lock(self.path.with_name(self.path.name + ".lock"),
                          f"checkpoint {str(self.path)!r}")
        self.spec = spec
        self.every = every
        self._last = time.perf_counter()

    def resume(self, result: dict, done_variable: str) -> np.ndarray | None:
        if not self.path.exists():
            return None
        from ..io import load

        where = f"checkpoint {str(self.path)!r}"
        try:
            previous = load(self.path)
        except (OSError, ValueError, KeyError) as err:  # (h5py's errors are OSErrors)
            raise ValueError(f"{where} cannot be read as a leglab result ({type(err).__name__}: "
                             f"{err}); remove it or choose another path") from None
        if previous.attrs.get("spec") != self.spec:
            raise ValueError(f"{where} holds a different sweep; "
                             "remove it or choose another path")
        version = previous.attrs.get("checkpoint_version")
        if version != __version__:
            raise ValueError(f"{where} was written by leglab {version}, not by this version "
                             f"({__version__}); remove it or choose another path")
        if previous.attrs.get("checkpoint_checksum") != checksum(previous):
            raise ValueError(f"{where} does not match its checksum: its data were changed or "
                             "damaged after it was written; remove it or choose another path")
        for name in result:
            result[name][...] = previous[name].values
        values = previous[done_variable].values.ravel()
        return ~np.isnan(values) if values.dtype.kind == "f" else values != -1

    def close(self) -> None:
        """Release the checkpoint's lock (the file stays, for a rerun to resume)."""
        self._lock.release()

    def due(self) -> bool:
        return time.perf_counter() - self._last > self.every

    def save(self, ds) -> None:
        from ..io import save

        save(ds.assign_attrs(checkpoint_version=__version__, checkpoint_checksum=checksum(ds)),
             self.path)
        self._last = time.perf_counter()
