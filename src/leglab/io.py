"""NetCDF input and output for leglab results (h5netcdf engine)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import xarray as xr

__all__ = ["save", "load", "is_partial", "result_path"]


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
