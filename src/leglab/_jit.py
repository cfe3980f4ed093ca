"""Compilation options shared by leglab's numba kernels, and how batches run on the threads."""

from __future__ import annotations

import sys
import threading
import types

import numba
from numba import njit

from . import _cache

_cache.install()  # before any kernel is decorated: every leglab module imports this one

#: Options for kernels that neither allocate nor return arrays.  They compile
#: without numba's reference counting (its runtime, NRT): in a branchy loop with
#: inlined helpers that take arrays, numba's pruning leaves atomic incref/decref
#: pairs on the model row and workspace arrays at every stage, which cost more
#: than the integration itself (measured: 6.6 → 3.4 µs per SLIP step on one
#: thread).  A kernel that allocates fails to compile under these options, so
#: the choice cannot go wrong silently.  ``_nrt`` is numba's own flag for this.
#: Every kernel releases the GIL: Python threads that call leglab run in parallel.
KERNEL = {"cache": True, "error_model": "numpy", "_nrt": False, "nogil": True}

#: Options for kernels that allocate (workspaces, batch drivers).
ALLOCATING = {"cache": True, "error_model": "numpy", "nogil": True}

#: chunks per thread of a batch kernel (see :func:`batch_chunks`)
CHUNKS_PER_THREAD = 8

# numba's default threading layer (workqueue) runs one parallel kernel at a time in a
# process: a second caller, from another Python thread, takes the serial twin instead.
_GATE = threading.Lock()


def batch_chunks(n_points: int) -> int:
    """How many interleaved chunks a batch kernel deals ``n_points`` to.

    One on one thread; otherwise several per thread, which numba hands out one at
    a time (the kernel runs inside ``numba.parallel_chunksize(1)``), so that a
    thread whose chunks held cheap points (runs that fell at once) takes more.
    """
    threads = numba.get_num_threads()
    return 1 if threads == 1 else max(1, min(n_points, CHUNKS_PER_THREAD * threads))


class BatchKernel:
    """A batch kernel whose last argument is its chunk count, compiled twice from one
    function: parallel over numba's threads, and serial for callers that find the
    parallel one busy (another Python thread runs it), each compiled on first use.

    ``kernel(n_points, *args)`` runs it.  The serial twin is a copy of the function
    under its own name, so that numba's cache keeps the two apart.
    """

    def __init__(self, func, what: str):
        self.py_func = func
        self.what = what
        self.parallel = njit(parallel=True, **ALLOCATING)(func)
        twin = types.FunctionType(func.__code__, func.__globals__, func.__name__ + "_serial",
                                  func.__defaults__, func.__closure__)
        twin.__qualname__ = func.__qualname__ + "_serial"
        twin.__module__ = func.__module__
        twin.__doc__ = func.__doc__
        self.serial = njit(**ALLOCATING)(twin)
        self.__doc__ = func.__doc__
        self.__name__ = func.__name__

    def __call__(self, n_points, *args):
        if _GATE.acquire(blocking=False):
            try:
                with numba.parallel_chunksize(1), compile_notice(self.parallel, self.what):
                    return self.parallel(*args, batch_chunks(n_points))
            finally:
                _GATE.release()
        with compile_notice(self.serial, self.what + " (serial)"):
            return self.serial(*args, 1)


def batch_kernel(what: str):
    """Decorator: the function as a :class:`BatchKernel` (its loop over chunks a
    ``prange``); ``what`` names it in the first-compile notice."""
    return lambda func: BatchKernel(func, what)


#: a kernel's first call that takes longer than this (s) says why on stderr
NOTICE_AFTER = 1.0
_NOTICED: set[str] = set()
_WARM: set[int] = set()  # kernels (by id) known to have run in this process


class compile_notice:
    """Context manager around a kernel call: if the kernel has not run in this process
    and the call takes over ``NOTICE_AFTER`` seconds (numba compiling it, or loading it
    from the cache slowly), say so once on stderr, so a first run is not silent."""

    def __init__(self, dispatcher, what: str):
        self._timer = None
        self._key = id(dispatcher)
        if self._key in _WARM or what in _NOTICED:
            return
        if dispatcher.signatures:  # (asking numba costs microseconds: once per kernel)
            _WARM.add(self._key)
            return
        self._timer = threading.Timer(NOTICE_AFTER, self._say, args=(what,))
        self._timer.daemon = True

    @staticmethod
    def _say(what):
        if what not in _NOTICED:
            _NOTICED.add(what)
            print(f"leglab: compiling the engine for {what} (first run only; cached afterwards)",
                  file=sys.stderr, flush=True)

    def __enter__(self):
        if self._timer is not None:
            self._timer.start()
        return self

    def __exit__(self, *exc):
        if self._timer is not None:
            self._timer.cancel()
            if exc[0] is None:
                _WARM.add(self._key)
        return False
