"""One BLAS thread per process: small dense products are ~100x slower on two OpenBLAS threads."""

from __future__ import annotations

_DONE = False


def one_blas_thread() -> None:
    """Limit BLAS/OpenMP pools of this process to one thread (once; idempotent)."""
    global _DONE
    if _DONE:
        return
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1, user_api="blas")
    _DONE = True
