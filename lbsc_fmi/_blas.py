"""One BLAS thread: what every episode runs with, in any process and import order.

NumPy and SciPy each load their own OpenBLAS (two libraries, two thread pools), and
threadpoolctl limits only the libraries loaded when it is called. A limit set before SciPy is
imported leaves SciPy's pool at its default: measured, an exported controller FMU run by a
fresh process then reduced in another order than the native master (u4 0.456 N apart from
step 504). So the limit is set after importing both. The controllers' matrices are tiny:
threads only cost (an idle pool spins and steals the other workers' cycles).
"""

from __future__ import annotations

from typing import Any

__all__ = ["blas_limited", "load_every_blas", "one_blas_thread"]


def load_every_blas() -> None:
    """Import NumPy and SciPy's linear algebra, so both BLAS libraries are loaded."""
    import numpy  # noqa: F401  (NumPy's OpenBLAS)
    import scipy.linalg  # noqa: F401  (SciPy's OpenBLAS)


def one_blas_thread() -> None:
    """Limit every BLAS library of the process to one thread from now on."""
    from threadpoolctl import threadpool_limits

    load_every_blas()
    threadpool_limits(limits=1, user_api="blas")


def blas_limited() -> Any:
    """A context in which every BLAS library of the process runs one thread (restored
    after); threadpoolctl's limiter."""
    from threadpoolctl import threadpool_limits

    load_every_blas()
    return threadpool_limits(limits=1, user_api="blas")
