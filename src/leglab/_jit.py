"""Compilation options shared by leglab's numba kernels, and how batches run on the threads."""

from __future__ import annotations

import os
import sys
import threading
from concurrent.futures import ThreadPoolExecutor

import numba
from numba import njit

from . import _cache

_cache.install()  # before any kernel is decorated: every leglab module imports this one

#: Options for kernels that neither allocate nor return arrays.  They compile
#: without numba's reference counting (its runtime, NRT): in a branchy loop with
#: inlined helpers that take arrays, numba's pruning leaves atomic incref/decref
#: pairs on the model row and workspace arrays at every stage, which cost more
#: than the integration itself.  A kernel that allocates fails to compile under these options, so
#: the choice cannot go wrong silently.  ``_nrt`` is numba's own flag for this.
#: Every kernel releases the GIL: Python threads that call leglab run in parallel.
KERNEL = {"cache": True, "error_model": "numpy", "_nrt": False, "nogil": True}

#: Options for kernels that allocate (workspaces, batch drivers).
ALLOCATING = {"cache": True, "error_model": "numpy", "nogil": True}

#: chunks per thread of a batch kernel (see :func:`batch_chunks`)
CHUNKS_PER_THREAD = 8
#: batches smaller than this run in the calling thread
MIN_PARALLEL = 32


def batch_chunks(n_points: int, min_parallel: int = MIN_PARALLEL) -> int:
    """How many interleaved chunks a batch kernel deals ``n_points`` to.

    One on one thread (``numba.get_num_threads()``, set by ``NUMBA_NUM_THREADS`` or
    ``numba.set_num_threads``) or for a small batch; otherwise several per thread, handed
    out one at a time, so that a thread whose chunks held cheap points (runs that fell
    at once) takes more.
    """
    threads = numba.get_num_threads()
    if threads == 1 or n_points < min_parallel:
        return 1
    return min(n_points, CHUNKS_PER_THREAD * threads)


class BatchKernel:
    """A batch kernel run chunk by chunk on a pool of Python threads.

    The kernel's last two arguments are ``(chunk, n_chunks)``: it computes the one chunk
    ``chunk`` of the batch dealt into ``n_chunks``.  It is compiled once, serial (no
    ``prange``: numba's default threading layer runs one parallel kernel at a time in a
    process), and releases the GIL, so that the calling thread and the pool's threads run
    it in parallel; each takes the next chunk when it is done (the threads' loads even
    out).  Calls from several Python threads share the pool.
    ``kernel(n_points, *args)`` runs the batch.
    """

    def __init__(self, func, what: str, min_parallel: int = MIN_PARALLEL):
        self.py_func = func
        self.what = what
        self.min_parallel = min_parallel
        self.kernel = njit(**ALLOCATING)(func)
        self.__doc__ = func.__doc__
        self.__name__ = func.__name__

    def __call__(self, n_points, *args):
        kernel = self.kernel
        n_chunks = batch_chunks(n_points, self.min_parallel)
        first = 0
        # a kernel compiles per argument types (e.g. per lane law): the first call of each
        # runs in this thread, before the pool calls it
        key = (id(kernel), *map(type, args))
        if key not in _WARM:
            with compile_notice(kernel, self.what, key=key):
                kernel(*args, 0, n_chunks)
            _WARM.add(key)
            first = 1
        if first == n_chunks:
            return
        if n_chunks == 1:
            kernel(*args, 0, 1)
            return
        todo = iter(range(first, n_chunks))
        lock = threading.Lock()
        stop = threading.Event()

        def work():
            while not stop.is_set():
                with lock:
                    chunk = next(todo, None)
                if chunk is None:
                    return
                kernel(*args, chunk, n_chunks)

        helpers = [_pool().submit(work) for _ in range(numba.get_num_threads() - 1)]
        try:
            work()  # the calling thread takes chunks too
        except BaseException:  # Ctrl-C: the helpers finish their chunk and take no more
            stop.set()
            raise
        finally:
            for helper in helpers:
                helper.result()


_POOLS: dict[int, ThreadPoolExecutor] = {}
_POOLS_LOCK = threading.Lock()


def _forget_pools_after_fork():
    """A forked child has none of its parent's threads: it makes its own pool."""
    global _POOLS_LOCK
    _POOLS.clear()
    _POOLS_LOCK = threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pools_after_fork)


def _pool() -> ThreadPoolExecutor:
    """The shared pool of helper threads, one fewer than ``numba.get_num_threads()`` (the
    caller is the last), one pool per thread count."""
    threads = numba.get_num_threads()
    with _POOLS_LOCK:
        pool = _POOLS.get(threads)
        if pool is None:
            pool = _POOLS[threads] = ThreadPoolExecutor(max(threads - 1, 1),
                                                        thread_name_prefix="leglab")
        return pool


def batch_kernel(what: str, min_parallel: int = MIN_PARALLEL):
    """Decorator: the function as a :class:`BatchKernel`; ``what`` names it in the
    first-compile notice; batches of fewer than ``min_parallel`` points run in the calling
    thread (a kernel whose points are long, as a quadruped's strides, is worth spreading
    from a few points on)."""
    return lambda func: BatchKernel(func, what, min_parallel)


#: a kernel's first call that takes longer than this (s) says why on stderr
NOTICE_AFTER = 1.0
#: no notices at all (``leglab.warmup``'s compiling processes, which report for themselves)
QUIET = False
_NOTICED: set[str] = set()
_WARM: set = set()  # kernels (by id; batch kernels by id and argument types) run in this process


class compile_notice:
    """Context manager around a kernel call: if the kernel has not run in this process
    and the call takes over ``NOTICE_AFTER`` seconds while numba is still compiling it (or
    loading it from the cache slowly), say so once on stderr, so a first run is not silent.
    A first call that is slow for its work, its kernel ready (numba has added the compiled
    version by then), says nothing: "compiling" is said only when compiling.  ``key`` names
    the call's specialisation (a batch kernel's argument types) where the kernel compiles
    one per call type."""

    def __init__(self, dispatcher, what: str, key=None):
        self._timer = None
        self._dispatcher = dispatcher
        self._key = id(dispatcher) if key is None else key
        if QUIET or self._key in _WARM or what in _NOTICED:
            return
        if key is None and dispatcher.signatures:  # (asking numba costs microseconds: once per kernel)
            _WARM.add(self._key)
            return
        self._compiled = len(dispatcher.overloads)
        self._timer = threading.Timer(NOTICE_AFTER, self._say, args=(what,))
        self._timer.daemon = True

    def _say(self, what):
        if len(self._dispatcher.overloads) > self._compiled:  # (ready: the time is the work's)
            return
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
