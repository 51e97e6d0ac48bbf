"""A fitting run's folder: one ``.npz`` per finished generation (GA) or step (gradient),
written atomically, and ``meta.json`` with what the run is.

A restarted run reads the folder, checks that ``meta.json`` describes the same run (the
optimiser's settings and the problem), and continues after the last finished record.
Each record is written to a temporary file in the folder and renamed into place
(:func:`modworm.io.atomic_path`), so a run killed while writing leaves the previous
records intact and no half-written one.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np

from modworm._errors import ModwormError
from modworm.io import atomic_path, save_npz_atomic

__all__ = ["FitStore"]


class FitStore:
    """Records ``{prefix}_{index:05d}.npz`` and ``meta.json`` in ``folder``."""

    def __init__(self, folder: str | os.PathLike, prefix: str):
        self.folder = Path(folder)
        self.prefix = prefix
        self._re = re.compile(rf"^{re.escape(prefix)}_(\d{{5}})\.npz$")

    # ----------------------------------------------------------------- meta
    def open(self, meta: dict) -> None:
        """Create the folder and ``meta.json``, or check an existing one matches ``meta``."""
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / "meta.json"
        text = json.dumps(meta, sort_keys=True, indent=1, default=_json_default)
        if path.exists():
            old = json.loads(path.read_text())
            new = json.loads(text)
            if old != new:
                diff = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
                raise ModwormError(
                    f"fit store {str(self.folder)!r} holds another run (meta.json differs in "
                    f"{', '.join(diff)}); use a new --store folder or the same settings."
                )
            return
        with atomic_path(path) as tmp:
            tmp.write_text(text)

    # ----------------------------------------------------------------- records
    def indices(self) -> list[int]:
        if not self.folder.is_dir():
            return []
        found = (self._re.match(p.name) for p in self.folder.iterdir())
        return sorted(int(m.group(1)) for m in found if m)

    def last(self) -> int | None:
        idx = self.indices()
        return idx[-1] if idx else None

    def path(self, index: int) -> Path:
        return self.folder / f"{self.prefix}_{index:05d}.npz"

    def write(self, index: int, **arrays) -> Path:
        return save_npz_atomic(self.path(index), **{k: np.asarray(v) for k, v in arrays.items()})

    def read(self, index: int) -> dict[str, np.ndarray]:
        with np.load(self.path(index), allow_pickle=False) as z:
            return {k: z[k] for k in z.files}

    def history(self) -> list[dict[str, np.ndarray]]:
        return [self.read(i) for i in self.indices()]


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON-serialisable: {type(o).__name__}")
