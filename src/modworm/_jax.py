"""JAX set-up used by modworm's compute entry points.

modworm computes in float64. Importing modworm changes no JAX setting; the public
entry points that compile code (``simulate``, body integrators, …) call
:func:`ensure_x64` first, which switches JAX to 64-bit mode once per process and
refuses to continue if 64-bit arrays were disabled on purpose afterwards.
"""

from __future__ import annotations

import jax

__all__ = ["ensure_x64", "single_threaded_blas"]


def ensure_x64() -> None:
    """Enable float64 in JAX (idempotent)."""
    if not jax.config.jax_enable_x64:
        jax.config.update("jax_enable_x64", True)


def single_threaded_blas(fn):
    """Run ``fn`` with the BLAS/LAPACK libraries (OpenBLAS, MKL) on one thread.

    A multi-threaded BLAS splits its reductions by the number of cores the process may
    use, so their rounding, and after a few seconds of closed loop the whole trajectory,
    depend on the machine. With one BLAS thread a spec and seed give the same bits on
    any core count (docs/engine.md, "The same answer on any number of cores"); the
    engine's own parallelism (XLA's threads, batches over worms) is unaffected. Uses
    ``threadpoolctl``, which limits the libraries already loaded and restores them after.
    """
    import functools

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        # load SciPy's LAPACK first (jaxlib's CPU solvers call it; it is otherwise loaded
        # during the first run, after the limit, and that run would use every core)
        import scipy.linalg.cython_lapack  # noqa: F401
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1, user_api="blas"):
            return fn(*args, **kwargs)

    return wrapper
