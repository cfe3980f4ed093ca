"""Compilation options shared by leglab's numba kernels."""

#: Options for kernels that neither allocate nor return arrays.  They compile
#: without numba's reference counting (its runtime, NRT): in a branchy loop with
#: inlined helpers that take arrays, numba's pruning leaves atomic incref/decref
#: pairs on the model row and workspace arrays at every stage, which cost more
#: than the integration itself (measured: 6.6 → 3.4 µs per SLIP step on one
#: thread).  A kernel that allocates fails to compile under these options, so
#: the choice cannot go wrong silently.  ``_nrt`` is numba's own flag for this.
KERNEL = {"cache": True, "error_model": "numpy", "_nrt": False}
