"""Where a sweep's blocks run: local threads, or the workers of a Dask cluster.

A backend takes the grid, the flat indices still to compute and the options, and
yields ``(flat indices, block result)`` as blocks finish; the sweep stores each as it
comes, so a stopped or failed run keeps every finished block.  :func:`backend_for`
picks one from the sweep's single ``client`` argument.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator

import numpy as np

#: points in the first block of a sweep (all blocks with a Dask client), by the grid's
#: ``block_kind``: its method, or "hopper" for every method of a hopper's map
FIRST_BLOCK = {"steps_to_fall": 4096, "apex_map": 128, "basin": 1024, "rough_ground": 4,
               "tolerance": 16, "hopper": 32, "model": 64}
#: the largest block, by method
MAX_BLOCK = {"steps_to_fall": 65536, "apex_map": 4096, "basin": 16384, "rough_ground": 256,
             "tolerance": 1024, "hopper": 256, "model": 4096}
#: the time (s) a block aims at, after the first
BLOCK_SECONDS = 0.25


def first_block(grid) -> int:
    """Points in a grid's first block: its own ``first_block`` (a map method's), else by its
    ``block_kind``."""
    return getattr(grid, "first_block", None) or FIRST_BLOCK[grid.block_kind]


def max_block(grid) -> int:
    return getattr(grid, "max_block", None) or MAX_BLOCK[grid.block_kind]


class LocalBackend:
    """Blocks one after the other on this process' threads (each block a parallel batch).

    With ``block_size`` None the first block has ``FIRST_BLOCK`` points and each next
    one is sized to take about ``BLOCK_SECONDS`` at the speed of the last (at most eight
    times larger, between ``FIRST_BLOCK`` and ``MAX_BLOCK``), so that a fast leg's sweep
    is not cut into many short batches.
    """

    def __init__(self, block_size: int | None = None):
        self.block_size = block_size

    def blocks(self, grid, todo, run_block, options) -> Iterator[tuple[np.ndarray, dict]]:
        method = grid.method
        adaptive = self.block_size is None
        size = first_block(grid) if adaptive else self.block_size
        start = 0
        while start < todo.size:
            flat = todo[start:start + size]
            start += flat.size
            t_block = time.perf_counter()
            yield flat, run_block(method, *grid.rows(flat), grid.aux, options)
            if adaptive:
                rate = flat.size / max(time.perf_counter() - t_block, 1e-6)
                size = int(min(max(rate * BLOCK_SECONDS, first_block(grid)), 8 * size,
                               max_block(grid)))


class DaskBackend:
    """Blocks as tasks on a Dask cluster (``dask.distributed.Client``), gathered as they
    finish.  A worker lost in the middle costs only its unfinished blocks, which the
    scheduler runs again elsewhere."""

    def __init__(self, client, block_size: int | None = None):
        self.client = client
        self.block_size = block_size

    def blocks(self, grid, todo, run_block, options) -> Iterator[tuple[np.ndarray, dict]]:
        from dask.distributed import as_completed

        size = self.block_size or first_block(grid)
        # a key of its own (hash=False): equal tables of consecutive sweeps would share one,
        # which the end of the first releases under the second's tasks
        aux = None if grid.aux is None else self.client.scatter(grid.aux, broadcast=True, hash=False)
        futures = {}
        for flat in (todo[i:i + size] for i in range(0, todo.size, size)):
            rows, y0, v0, energy = grid.rows(flat)
            futures[self.client.submit(run_block, grid.method, rows, y0, v0, energy, aux, options,
                                       pure=False)] = flat
        try:
            for future in as_completed(futures):
                yield futures[future], future.result()
        finally:  # stopped early: drop what is still queued
            self.client.cancel([f for f in futures if not f.done()])


def backend_for(client=None, block_size: int | None = None):
    """The backend for a sweep: a Dask client's cluster, or local threads (None).
    ``block_size`` (points per block; None: sized as the sweep goes) is checked here, before
    any work."""
    if block_size is not None and (isinstance(block_size, bool) or not isinstance(block_size, (int, np.integer))
                                   or block_size < 1):
        raise ValueError(f"block_size must be an integer >= 1 (points per block) or None; got {block_size!r}")
    if client is None:
        return LocalBackend(block_size)
    return DaskBackend(client, block_size)


@contextlib.contextmanager
def connected(address: str | None):
    """A Dask client for a scheduler address ("tcp://host:8786"), closed on exit; None
    for local threads.  The command line's ``--scheduler`` (or ``DASK_SCHEDULER_ADDRESS``)
    comes here."""
    if not address:
        yield None
        return
    try:
        from dask.distributed import Client
    except ImportError as err:  # pragma: no cover - dask is a declared dependency
        raise ValueError("scheduler needs dask.distributed: pip install 'leglab[dask]'") from err
    try:
        client = Client(address, timeout=10)
    except OSError as err:
        raise ValueError(f"scheduler: cannot reach the Dask scheduler at {address!r} ({err})") from None
    try:
        yield client
    finally:
        client.close()
