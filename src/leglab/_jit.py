"""Compilation options shared by leglab's numba kernels, and how batches are split."""

import numba

#: Options for kernels that neither allocate nor return arrays.  They compile
#: without numba's reference counting (its runtime, NRT): in a branchy loop with
#: inlined helpers that take arrays, numba's pruning leaves atomic incref/decref
#: pairs on the model row and workspace arrays at every stage, which cost more
#: than the integration itself (measured: 6.6 → 3.4 µs per SLIP step on one
#: thread).  A kernel that allocates fails to compile under these options, so
#: the choice cannot go wrong silently.  ``_nrt`` is numba's own flag for this.
KERNEL = {"cache": True, "error_model": "numpy", "_nrt": False}

#: chunks per thread of a batch kernel (see :func:`batch_chunks`)
CHUNKS_PER_THREAD = 8


def batch_chunks(n_points: int) -> int:
    """How many interleaved chunks a batch kernel deals ``n_points`` to.

    One on one thread; otherwise several per thread, which numba hands out one at
    a time (call the kernel inside ``numba.parallel_chunksize(1)``), so that a
    thread whose chunks held cheap points (runs that fell at once) takes more.
    """
    threads = numba.get_num_threads()
    return 1 if threads == 1 else max(1, min(n_points, CHUNKS_PER_THREAD * threads))
