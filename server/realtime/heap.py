"""Keep Python's cyclic garbage collector from pausing a live session.

A full collection walks every tracked object. After start-up the heap holds hundreds of thousands
of them (the web framework, the estimator, numba's compiled kernels), so a full collection took
40–110 ms in the server and in each worker — the longest stalls behind the tail latency. Objects
that exist once start-up is done live as long as the process: freezing them takes them out of
every later collection, which then walks only what the sessions allocate.
"""

import gc


def freeze_startup_heap() -> None:
    """Collect start-up garbage once, then exempt the survivors from all later collections."""
    gc.collect()
    gc.freeze()
