"""Result datasets (xarray) and their NetCDF files."""

from __future__ import annotations

import datetime as _dt
import json
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import xarray as xr

from modworm._errors import ModwormError
from modworm.io import atomic_path

__all__ = ["neural_dataset", "save_dataset", "load_dataset", "config_of"]


def _groups(neurons: Sequence[str]) -> np.ndarray:
    try:
        from modworm.data import catalogue

        cat = catalogue()
        known = dict(zip(cat.names, cat.group, strict=True))
        return np.array([known.get(n, "unknown") for n in neurons], dtype=str)
    except Exception:  # catalogue unavailable (no cect): groups are optional metadata
        return np.array(["unknown"] * len(neurons), dtype=str)


def neural_dataset(
    t: np.ndarray,
    neurons: Sequence[str],
    V: np.ndarray,
    s: np.ndarray,
    Vth: np.ndarray,
    *,
    I_ext: np.ndarray | None = None,
    config: dict | None = None,
    status: str = "success",
) -> xr.Dataset:
    """Assemble the dataset of a nervous-system run (dims ``time``, ``neuron``)."""
    neurons = [str(n) for n in neurons]
    coords = {
        "time": ("time", np.asarray(t, float), {"units": "s", "long_name": "time"}),
        "neuron": ("neuron", np.array(neurons, dtype=str)),
        "group": ("neuron", _groups(neurons), {"long_name": "neuron group"}),
    }
    data = {
        "V": (("time", "neuron"), np.asarray(V), {"units": "mV", "long_name": "membrane voltage"}),
        "s": (("time", "neuron"), np.asarray(s), {"units": "1", "long_name": "synaptic activity"}),
        "Vth": (
            ("time", "neuron"),
            np.asarray(Vth),
            {"units": "mV", "long_name": "resting potential of the network (Vth)"},
        ),
    }
    if I_ext is not None:
        I_ext = np.asarray(I_ext)
        cols = np.nonzero(np.any(I_ext != 0, axis=0))[0]
        coords["stimulated_neuron"] = (
            "stimulated_neuron",
            np.array([neurons[c] for c in cols], dtype=str),
        )
        data["stimulus"] = (
            ("time", "stimulated_neuron"),
            I_ext[:, cols],
            {"units": "pA", "long_name": "external current"},
        )
    from modworm import __version__

    attrs = {
        "title": "modworm nervous-system simulation",
        "modworm_version": __version__,
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "status": status,
        "config": json.dumps(config or {}, sort_keys=True, default=str),
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def config_of(ds: xr.Dataset) -> dict:
    """The model configuration stored in a result's attributes."""
    return json.loads(ds.attrs.get("config", "{}"))


def save_dataset(ds: xr.Dataset, path: str | Path) -> Path:
    """Write a result to NetCDF (HDF5 via h5netcdf) atomically."""
    path = Path(path)
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine="h5netcdf")
    return path


def save_with_fallback(ds: xr.Dataset, path: str | Path) -> tuple[Path, str | None]:
    """Write a result to ``path``; if that fails, to the same name in the working
    directory, then in the temporary folder, so that a computed result is never lost.

    Returns ``(where it was written, why path failed or None)``; raises ``OSError`` only
    when every place failed.
    """
    import tempfile

    path = Path(path)
    try:
        return save_dataset(ds, path), None
    except OSError as e:
        why = f"{type(e).__name__}: {e.strerror or e}"
        last: OSError = e
    for folder in (Path.cwd(), Path(tempfile.gettempdir())):
        alt = folder / path.name
        if alt.resolve() == path.resolve():
            continue
        if alt.exists():
            alt = folder / f"{path.stem}.{os.getpid()}{path.suffix}"
        try:
            return save_dataset(ds, alt), why
        except OSError as e:
            last = e
    raise last


def load_dataset(path: str | Path) -> xr.Dataset:
    """Read a result file written by :func:`save_dataset` (fully loaded, file closed)."""
    p = Path(path)
    if not p.exists():
        raise ModwormError(f"result file {str(p)!r} does not exist; check the path.")
    try:
        with xr.open_dataset(p, engine="h5netcdf") as ds:
            return ds.load()
    except (OSError, ValueError) as e:
        raise ModwormError(
            f"{str(p)!r} is not a readable modworm NetCDF result ({e}); produce one with "
            "`modworm simulate … --out FILE.nc`."
        ) from None
