"""Compiled per-tick kernels: numba's ``njit`` with an on-disk cache, or the plain function.

The closed loop's systems call a few small numeric kernels on every control tick (the
estimator's filter step, the wrench law, the allocator's active-set solve, the ellipse's
contact frames and the grasp map, the loss detector, the differential robots' wheel
drive, feedback linearisation and law: ``systems/law_kernels.py``). On arrays of
3-9 entries numpy spends microseconds per operation in dispatch; a kernel compiled by
numba does the whole step in well under one. Each kernel is written in plain Python on
numpy scalars and loops, and its module keeps the numpy version beside it as the tests'
reference (to 1e-12).

Compilation costs about a second per kernel, paid once per machine: ``cache=True``
writes the machine code next to the module (``__pycache__``) or, where that is not
writable, to numba's per-user cache directory (``NUMBA_CACHE_DIR`` chooses another).
Where no cache location is writable the kernels are compiled in each process instead,
and without numba (or with ``DRAKE_PUSH_JIT=0``) they run as plain Python, giving the
same numbers more slowly.
"""

from __future__ import annotations

import os
import warnings

try:  # numba is a dependency; the fall-back keeps the package importable without it
    import numba
except ImportError:  # pragma: no cover - exercised only where numba is missing
    numba = None

ENABLED = numba is not None and os.environ.get("DRAKE_PUSH_JIT", "1") != "0"
KERNELS: list = []  # every compiled kernel of this process, for compiled_signatures()


def kernel(func):
    """``func`` compiled in nopython mode with the on-disk cache (module docstring), or
    ``func`` itself when compilation is off. The plain function stays reachable as
    ``.py_func`` either way."""
    if not ENABLED:
        func.py_func = func
        return func
    try:
        compiled = numba.njit(cache=True, nogil=True)(func)
    except RuntimeError:  # no writable cache location: compile in each process
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            compiled = numba.njit(cache=False, nogil=True)(func)
    KERNELS.append(compiled)
    return compiled


def compiled_signatures() -> dict[str, int]:
    """For every kernel defined so far, how many type signatures this process holds
    machine code for (compiled, or loaded from the cache on its first call); empty
    when compilation is off. A kernel's first call in a process is where its cost
    (a second to compile, milliseconds to load) is paid."""
    return {f"{k.py_func.__module__}.{k.py_func.__qualname__}": len(k.signatures) for k in KERNELS}
