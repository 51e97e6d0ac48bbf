"""A fixed-size ring buffer of past ΔV for delayed feedback inside ``lax.scan``."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float, Int

from modworm._errors import ModwormError
from modworm._jax import ensure_x64

__all__ = ["DelayBuffer"]


class DelayBuffer(eqx.Module):
    """The last ``capacity`` values of a vector, as a pure pytree (scan-state friendly).

    ``push`` returns a new buffer; ``read(k)`` gives the value pushed ``k`` pushes ago
    (``read(0)`` = the latest). Entries never pushed read as the fill value of
    :meth:`init` (0 = ΔV at rest, i.e. no feedback from before the run started).

    For a feedback delay of ``d`` steps use ``capacity = d + 1`` and, at grid step k,
    ``buf = buf.push(dV_k)`` then ``buf.read(d)`` = ΔV at step k - d.

    Attributes
    ----------
    values : array, shape (capacity, n)
    head : int array, shape ()
        Slot of the latest push.
    """

    values: Float[Array, "capacity n"]
    head: Int[Array, ""]

    @classmethod
    def init(cls, capacity: int, n: int, fill: float = 0.0) -> DelayBuffer:
        """An empty buffer of ``capacity`` slots for vectors of length ``n``."""
        ensure_x64()
        for name, v, low in (("capacity", capacity, 1), ("n", n, 0)):
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                raise ModwormError(
                    f"DelayBuffer.init: {name} must be an integer >= {low}; got {v!r}."
                )
        return cls(
            values=jnp.full((capacity, n), fill, dtype=float),
            head=jnp.asarray(capacity - 1, dtype=jnp.int32),
        )

    @property
    def capacity(self) -> int:
        """Number of slots (static)."""
        return self.values.shape[0]

    def push(self, x: Float[Array, " n"]) -> DelayBuffer:
        """A new buffer with ``x`` as the latest entry (the oldest is dropped)."""
        head = (self.head + 1) % self.capacity
        return DelayBuffer(values=self.values.at[head].set(x), head=head)

    def read(self, steps_back: int | Int[Array, ""]) -> Float[Array, " n"]:
        """The entry pushed ``steps_back`` pushes ago (0 = the latest)."""
        if not isinstance(steps_back, jax.core.Tracer):
            k = int(steps_back)
            if not 0 <= k < self.capacity:
                raise ModwormError(
                    f"DelayBuffer.read: steps_back must be in [0, {self.capacity - 1}] for a "
                    f"buffer of {self.capacity} slots; got {steps_back!r}. Make the buffer "
                    "with capacity = delay_steps + 1."
                )
        return self.values[(self.head - steps_back) % self.capacity]
