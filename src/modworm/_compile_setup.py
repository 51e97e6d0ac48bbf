"""Process set-up of the command line: XLA:CPU options and the compilation cache.

Library code never calls these (importing modworm changes no JAX or XLA setting):
:func:`modworm.cli.main` does, before JAX starts. This module imports no JAX at
import time, so that ``XLA_FLAGS`` can still be set after importing it.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

__all__ = [
    "CLI_XLA_OPTIONS",
    "NO_COMPILE_CACHE_ENV",
    "compile_cache_dir",
    "enable_compile_cache",
    "with_cli_xla_flags",
]


#: XLA:CPU options of the command line (docs/integrator.md, "Cost"): the older fusion
#: emitters (faster loop, ~40 % less compile time), and while loops that move at most
#: 400 kB per iteration compiled into one native function instead of one runtime call
#: per fused kernel. The body's substep loop (~240 kB per iteration) qualifies and runs
#: about twice as fast; the nervous system's loops, each over 623 kB matrices, do not
#: (their mat-vecs are faster through the runtime's library calls).
CLI_XLA_OPTIONS = (
    "--xla_cpu_use_fusion_emitters=false",
    "--xla_backend_extra_options=xla_cpu_small_while_loop_byte_threshold=400000",
)


def with_cli_xla_flags(current: str | None) -> str:
    """``XLA_FLAGS`` with each CLI option added unless the user set that flag already."""
    parts = (current or "").split()
    names = {p.split("=", 1)[0] for p in parts}
    parts += [opt for opt in CLI_XLA_OPTIONS if opt.split("=", 1)[0] not in names]
    return " ".join(parts)


#: Environment variable that turns the command line's compilation cache off.
NO_COMPILE_CACHE_ENV = "MODWORM_NO_COMPILE_CACHE"


def compile_cache_dir() -> Path:
    """Where the command line keeps compiled programs: ``user_cache_dir("modworm")/jax``."""
    import platformdirs

    return Path(platformdirs.user_cache_dir("modworm")) / "jax"


#: The JAX options of the cache, by the environment variables JAX reads them from when it
#: is imported (``JAX_`` and the option's name in capitals).
_CACHE_OPTIONS = (
    "jax_compilation_cache_dir",
    "jax_persistent_cache_min_compile_time_secs",
    "jax_persistent_cache_min_entry_size_bytes",
)


def enable_compile_cache(
    path: str | os.PathLike | None = None, *, defer: bool = False
) -> str | None:
    """Turn on JAX's persistent compilation cache in ``path`` (default: the user cache).

    Every program is cached, however quickly it compiled (``min_compile_time_secs`` 0:
    the set-up runs some 140 small programs at 10–30 ms each), also in a directory
    configured for JAX already unless its thresholds are set by their environment
    variables. The directory is not
    trimmed (JAX's size limit needs the ``filelock`` package); it holds a few MB per
    model structure and can be deleted at any time. A cache directory configured for JAX already
    (``JAX_COMPILATION_CACHE_DIR``) is kept. Returns the directory in use, or
    ``None`` when the cache stays off (``MODWORM_NO_COMPILE_CACHE`` set to anything
    but ``0``/empty).

    With ``defer`` (the command line's commands that only list or describe), JAX is not
    imported here if it is not yet: the options go to the environment variables JAX
    reads when it is imported (``JAX_COMPILATION_CACHE_DIR``, …; each unless set), so
    that such a command starts without JAX's import and a later JAX in the process
    still caches.
    """
    if os.environ.get(NO_COMPILE_CACHE_ENV, "") not in ("", "0"):
        return None
    if defer and "jax" not in sys.modules:
        for option in _CACHE_OPTIONS[1:]:
            os.environ.setdefault(option.upper(), "0")
        where = os.environ.get("JAX_COMPILATION_CACHE_DIR")
        if where:
            return where
        path = compile_cache_dir() if path is None else path
        os.environ[_CACHE_OPTIONS[0].upper()] = str(path)
        return str(path)
    import jax

    # every program cached, also in a folder the user gave JAX (JAX_COMPILATION_CACHE_DIR):
    # with JAX's default thresholds the ~25 small programs of a run (10–60 ms each) were
    # compiled again by every run, 1.4 s of a repeated 1 s run
    for option, zero in zip(_CACHE_OPTIONS[1:], (0.0, 0), strict=True):
        if option.upper() not in os.environ:
            jax.config.update(option, zero)
    if jax.config.jax_compilation_cache_dir:
        return jax.config.jax_compilation_cache_dir
    path = compile_cache_dir() if path is None else path
    jax.config.update(_CACHE_OPTIONS[0], str(path))
    return str(path)
