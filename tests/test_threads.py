"""leglab called from many Python threads at once: the same numbers as serial calls.

The kernels keep no shared mutable state and release the GIL; batches run their chunks
on a shared pool of threads (see leglab._jit.BatchKernel).
"""

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np

import leglab

SLIP = leglab.SpringMass(leglab.Telescopic(1.0, 20e3), 80.0, math.radians(68))
CHEETAH = leglab.SpringMass(leglab.Pantograph.from_k10(500.0, rest_length=0.16, nu2=0.5, d14=0.1),
                            0.5, math.radians(65))


def work(k):
    """A mix of single steps, batches (lanes and the two-lane path) and fixed points."""
    speed = 4.5 + 0.05 * k
    one = leglab.step(SLIP, 1.0, speed)
    batch = leglab.steps_to_fall(SLIP, np.full(64, 1.0), np.linspace(4.0, 6.0, 64) + 0.01 * k)
    mixed = leglab.steps_to_fall([SLIP, CHEETAH], [1.0, 0.16], [speed, 1.5])
    fp = leglab.fixed_points(CHEETAH, CHEETAH.energy(0.16, 1.4 + 0.01 * k), samples=60)
    return (one.apex_height, one.speed, batch.steps.tolist(), batch.apex_height.tolist(),
            mixed.steps.tolist(), [(p.apex_height, p.multiplier) for p in fp])


def test_eight_threads_give_the_serial_results():
    serial = [work(k) for k in range(16)]
    with ThreadPoolExecutor(max_workers=8) as pool:
        threaded = list(pool.map(work, range(16)))
    assert threaded == serial  # bit for bit: the same arithmetic on every path
    assert any(len(s[-1]) for s in serial)  # the comparison covered fixed points


def test_chunks_on_the_pool_equal_one_chunk():
    """The batch dealt to 16 chunks on the thread pool against one chunk, bit for bit."""
    from leglab.engine.batch import LANE_LAW_TYPES, lane_law, lanes_kernel
    from leglab.engine._layout import OUT_WIDTH
    from leglab.engine.step import Batch
    from leglab.runner import pack_models

    rows, aux = pack_models([SLIP] * 100)
    y = np.full(100, 1.0)
    v = np.linspace(4.0, 6.0, 100)
    results = []
    for chunks in (16, 1):
        out = np.empty((100, OUT_WIDTH))
        count = np.empty(100, np.int32)
        status = np.empty(100, np.int8)
        batch = Batch(rows, aux, y, v, 25, 1e-10, 1e-12, out, count, status, True)
        for c in range(chunks):
            lanes_kernel.kernel(batch, LANE_LAW_TYPES[lane_law(rows)], c, chunks)
        results.append((out.copy(), count.copy(), status.copy()))
    for a, b in zip(*results):
        np.testing.assert_array_equal(a, b)
    assert results[0][1].max() == 25 and results[0][1].min() < 25


def test_batches_in_a_forked_child():
    """A process forked after the pool started (multiprocessing's default on Linux) makes its
    own pool: its batches do not wait on threads it does not have."""
    import multiprocessing

    ys, vs = np.full(64, 1.0), np.linspace(4.0, 6.0, 64)
    here = leglab.steps_to_fall(SLIP, ys, vs).steps  # starts the pool in this process
    with multiprocessing.get_context("fork").Pool(1) as pool:
        there = pool.apply_async(_child_batch, (ys, vs)).get(timeout=120)
    np.testing.assert_array_equal(there, here)


def _child_batch(ys, vs):
    return leglab.steps_to_fall(SLIP, ys, vs).steps
