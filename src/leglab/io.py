"""NetCDF input and output for leglab results (h5netcdf engine)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import xarray as xr

__all__ = ["save", "load", "is_partial", "result_path", "save_result", "partial_results",
           "writable_folder", "writable_file", "InUse", "lock"]


class InUse(ValueError):
    """Another run holds the lock of a checkpoint or an output folder."""


class lock:
    """An exclusive lock on ``path`` (a lock file, made if missing) for one run, refused with
    :class:`InUse` where another process, or another run in this one, holds it: two runs on
    one checkpoint or into one output folder would overwrite each other's results.  Held
    until :meth:`release` (or the end of a ``with`` block, or of the process)."""

    def __init__(self, path: str | os.PathLike, what: str):
        self.path = Path(path)
        self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            import fcntl

            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except ImportError:  # (no fcntl: not a POSIX system; no lock)
            pass
        except OSError:
            os.close(self._fd)
            self._fd = None
            raise InUse(f"{what} is in use by another leglab run (its lock {str(self.path)!r} is "
                        "held); wait for it, or choose another path") from None

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # (closing the descriptor releases the lock)
            self._fd = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()


def _probe(folder: Path, what: str, path: Path) -> None:
    try:
        fd, name = tempfile.mkstemp(prefix=".leglab-probe-", dir=folder)
    except OSError as err:
        raise ValueError(f"{what} {str(path)!r} cannot be written: {err.strerror or err}") from None
    os.close(fd)
    os.unlink(name)


def writable_folder(path: str | os.PathLike, what: str = "out") -> Path:
    """``path`` as a folder that exists and takes files (made, with its parents, if missing),
    checked by writing a probe file into it; a ValueError naming ``what`` and the path
    otherwise.  The command line checks its ``--out`` so, before any work."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{what} {str(path)!r} is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ValueError(f"{what} {str(path)!r} cannot be made: {err.strerror or err}") from None
    _probe(path, what, path)
    return path


def writable_file(path: str | os.PathLike, what: str = "checkpoint") -> Path:
    """``path`` as a file that can be written (its folder made if missing, a probe written
    beside it), or a ValueError naming ``what`` and the path: checked before the work whose
    result goes there."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{what} {str(path)!r} is a folder, not a file")
    try:
        writable_folder(path.parent, what="its folder")
    except ValueError as err:
        raise ValueError(f"{what} {str(path)!r} cannot be written: {err}") from None
    if path.exists() and not os.access(path, os.W_OK):
        raise ValueError(f"{what} {str(path)!r} cannot be written: permission denied")
    return path


def save(ds: xr.Dataset, path: str | os.PathLike) -> Path:
    """Write a result to NetCDF-4 (h5netcdf), atomically: a stopped write never
    leaves a truncated file behind, and two writers of one path never share a temporary
    file (each writes its own, then renames it into place).  Returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        ds.to_netcdf(tmp, engine="h5netcdf", invalid_netcdf=False)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def is_partial(ds: xr.Dataset) -> bool:
    """Whether ``ds`` is a map that was stopped before every point was computed (its
    ``complete`` attribute is 0)."""
    return int(ds.attrs.get("complete", 1)) == 0


_PARTIAL: list[Path] = []  # the partial results save_result wrote, until taken


def save_result(ds: xr.Dataset, path: str | os.PathLike) -> Path:
    """:func:`save` a map where the command line and the experiments write it: a complete one
    to ``path``, a partial one (stopped by Ctrl-C) beside it (:func:`result_path`), never over
    a complete result.  Returns where it was written."""
    target = save(ds, result_path(path, ds))
    if is_partial(ds):
        _PARTIAL.append(target)
    return target


def partial_results() -> list[Path]:
    """The partial results :func:`save_result` wrote since the last call (and forgets them):
    the command line exits with status 130 after a command that wrote any."""
    taken = list(_PARTIAL)
    _PARTIAL.clear()
    return taken


def result_path(path: str | os.PathLike, ds: xr.Dataset) -> Path:
    """Where the command line writes ``ds``: ``path`` itself for a complete result, and
    ``<stem>.partial<suffix>`` beside it for a partial one, so that an interrupted run never
    overwrites a complete result of an earlier one."""
    path = Path(path)
    return path.with_name(f"{path.stem}.partial{path.suffix}") if is_partial(ds) else path


def load(path: str | os.PathLike) -> xr.Dataset:
    """Read a result saved by :func:`save` fully into memory."""
    path = Path(path)
    if not path.exists():
        raise ValueError(f"path {str(path)!r} does not exist")
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()
