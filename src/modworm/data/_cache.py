"""A small on-disk cache of parsed data (``.npz``), keyed by versions and source files.

Location: ``$MODWORM_CACHE_DIR`` if set, else ``platformdirs.user_cache_dir("modworm")``.
A cache file is named ``<what>-<key>.npz``; the key hashes the modworm version, the
cect version, a format number and the path, size and modification time of every
source file, so editing or upgrading a source invalidates it. Files are written
atomically. A file that cannot be read, or whose stored key differs, is ignored and
rebuilt. A folder that cannot be written only disables caching.
"""

from __future__ import annotations

import hashlib
import logging
import os
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from modworm import __version__
from modworm._errors import ModwormError
from modworm.data._cect import cect_version
from modworm.io._files import load_npz, save_npz_atomic

logger = logging.getLogger(__name__)

#: Bump when the layout of a cached file changes.
CACHE_FORMAT = 2
_KEY = "__cache_key__"


def cache_dir() -> Path:
    """The folder of modworm's cache (not created here)."""
    env = os.environ.get("MODWORM_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    import platformdirs

    return Path(platformdirs.user_cache_dir("modworm"))


def cache_key(what: str, sources: Iterable[Path]) -> str:
    """A hex key for ``what`` built from the versions and each source's path, size and mtime."""
    h = hashlib.sha256()
    h.update(f"{what}|modworm {__version__}|cect {cect_version()}|format {CACHE_FORMAT}".encode())
    for p in sources:
        st = Path(p).stat()
        h.update(f"|{Path(p).resolve()}|{st.st_size}|{st.st_mtime_ns}".encode())
    return h.hexdigest()[:20]


def cache_path(what: str, sources: Iterable[Path]) -> Path:
    """Where the cached arrays of ``what`` for these sources live."""
    return cache_dir() / f"{what}-{cache_key(what, list(sources))}.npz"


def cached_arrays(
    what: str,
    sources: Iterable[Path],
    build: Callable[[], dict[str, np.ndarray]],
    *,
    required: Iterable[str] = (),
) -> dict[str, np.ndarray]:
    """Arrays from the cache if present and valid, else ``build()`` (then stored).

    Parameters
    ----------
    what : str
        Name of the cached item (part of the file name).
    sources : iterable of Path
        The files the arrays are parsed from.
    build : callable
        Parses the sources; returns a dict of plain (non-object) arrays.
    required : iterable of str
        Arrays a cache file must hold to be used (else it is rebuilt).
    """
    sources = list(sources)
    key = cache_key(what, sources)
    path = cache_dir() / f"{what}-{key}.npz"
    if path.is_file():
        try:
            arrays = load_npz(path, what="cache file")
            stored = str(arrays.pop(_KEY, np.array("")))
            if stored == key and all(k in arrays for k in required):
                return arrays
            logger.info("cache file %s has a foreign key or lacks arrays; rebuilding it", path)
        except ModwormError as e:
            logger.info("ignoring unreadable cache file %s (%s); rebuilding it", path, e)
    arrays = build()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        save_npz_atomic(path, **arrays, **{_KEY: np.array(key)})
    except (OSError, ModwormError) as e:
        logger.info("could not write cache file %s (%s); continuing without cache", path, e)
    return arrays
