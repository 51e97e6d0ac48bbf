"""DelayBuffer: ring buffer of past ΔV for the scan state."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from modworm._errors import ModwormError
from modworm.feedback import DelayBuffer


def test_push_read_semantics():
    b = DelayBuffer.init(3, 2, fill=-1.0)
    assert b.capacity == 3
    np.testing.assert_array_equal(b.read(2), [-1.0, -1.0])
    for k in range(5):
        b = b.push(jnp.array([k, 10.0 * k]))
    np.testing.assert_array_equal(b.read(0), [4.0, 40.0])
    np.testing.assert_array_equal(b.read(2), [2.0, 20.0])
    with pytest.raises(ModwormError, match=r"steps_back must be in \[0, 2\]"):
        b.read(3)
    with pytest.raises(ModwormError, match="capacity"):
        DelayBuffer.init(0, 2)


def test_delay_under_jit_and_scan():
    d, n, T = 7, 3, 40
    xs = jnp.arange(T * n, dtype=float).reshape(T, n)

    @jax.jit
    def run(xs):
        def body(buf, x):
            buf = buf.push(x)
            return buf, buf.read(d)

        return jax.lax.scan(body, DelayBuffer.init(d + 1, n), xs)[1]

    out = np.asarray(run(xs))
    np.testing.assert_array_equal(out[d:], np.asarray(xs[:-d]))
    np.testing.assert_array_equal(out[:d], 0.0)


def test_traced_read_index():
    b = DelayBuffer.init(4, 1)
    for k in range(4):
        b = b.push(jnp.array([float(k)]))
    got = jax.jit(lambda buf, k: buf.read(k))(b, jnp.asarray(1))
    np.testing.assert_array_equal(got, [2.0])
