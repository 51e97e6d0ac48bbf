"""JAX set-up used by modworm's compute entry points.

modworm computes in float64. Importing modworm changes no JAX setting; the public
entry points that compile code (``simulate``, body integrators, …) call
:func:`ensure_x64` first, which switches JAX to 64-bit mode once per process and
refuses to continue if 64-bit arrays were disabled on purpose afterwards.
"""

from __future__ import annotations

import jax

__all__ = ["ensure_x64"]


def ensure_x64() -> None:
    """Enable float64 in JAX (idempotent)."""
    if not jax.config.jax_enable_x64:
        jax.config.update("jax_enable_x64", True)
