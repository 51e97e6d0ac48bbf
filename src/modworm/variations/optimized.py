"""Optimised connectome (paper §3.8.2, Table 1 row 2, SM §XIII, Fig. S13): the updated
connectome with every connection scaled by factors α fitted to forward locomotion
(:mod:`modworm.fitting`, ``modworm fit ga``).

Not registered under a fixed name: the factors come from a fit, so the variation is made
from its result with :func:`optimized_connectome` (``modworm variations compare
--optimized STORE``).
"""

from __future__ import annotations

import json
import os
import tomllib
from pathlib import Path

import numpy as np

from modworm._errors import ModwormError
from modworm.io import load_npy
from modworm.variations.registry import Variation
from modworm.variations.scales import ConnectionScales

__all__ = ["optimized_connectome"]


def _from_store(path: Path) -> tuple[np.ndarray, str | None]:
    alpha_file = path / "best_alpha.npy"
    if not alpha_file.is_file():
        raise ModwormError(
            f"fit store {str(path)!r} has no best_alpha.npy; finish a fit into it first "
            "(modworm fit ga SPEC --store DIR ...)."
        )
    connectome = None
    meta = path / "meta.json"
    if meta.is_file():
        spec = json.loads(meta.read_text()).get("spec")
        if isinstance(spec, str):
            connectome = tomllib.loads(spec).get("model", {}).get("connectome")
    return load_npy(alpha_file, what="scale factors file"), connectome


def optimized_connectome(
    alpha: np.ndarray | str | os.PathLike,
    *,
    connectome: str | None = None,
    name: str = "optimized",
) -> Variation:
    """The variation "connectome × fitted scale factors".

    Parameters
    ----------
    alpha:
        The factors (one per connection of :meth:`ConnectionScales.of
        <modworm.variations.scales.ConnectionScales.of>` the model on ``connectome``): an
        array, a ``.npy`` file, or a fit store folder (its ``best_alpha.npy``; its
        ``meta.json`` names the connectome the fit ran on).
    connectome:
        The connectome the factors belong to; default the store's, else
        ``cook2019-adjusted`` (the paper optimised the updated connectome).
    name:
        The variation's name (the row label of ``variations compare``).

    Ensembles add ±10 % noise on every weight per trial, as for the updated connectome.
    """
    store_connectome = None
    if isinstance(alpha, str | os.PathLike):
        p = Path(alpha)
        if p.is_dir():
            a, store_connectome = _from_store(p)
        elif p.is_file():
            a = load_npy(p, what="scale factors file")
        else:
            raise ModwormError(
                f"optimized_connectome: {str(p)!r} is neither a fit store folder nor a .npy "
                "file of scale factors."
            )
    else:
        a = np.asarray(alpha)
    a = np.asarray(a, dtype=np.float64)
    if a.ndim != 1 or a.size == 0 or not np.all(np.isfinite(a)):
        raise ModwormError(
            f"optimized_connectome: the scale factors must be one finite vector; got shape "
            f"{a.shape}."
        )
    conn = connectome or store_connectome or "cook2019-adjusted"

    def system(s):
        scales = ConnectionScales.of(s)
        if scales.size != a.size:
            raise ModwormError(
                f"optimized_connectome: {a.size} scale factors, but the model on {conn!r} "
                f"has {scales.size} connections ({scales.n_syn} synapses + {scales.n_gap} "
                "gap junctions); the factors belong to another connectome (pass "
                "connectome=... or fit on this one)."
            )
        return scales.apply(s, a)

    return Variation(
        name=name,
        title="Optimized connectomes (w.r.t FWD locomotion)",
        source="paper §3.8.2, Table 1 row 2, SM §XIII, Fig. S13",
        description=f"{conn} with every connection scaled by fitted factors α "
        f"({a.size} factors, range [{a.min():.3g}, {a.max():.3g}])",
        system=system,
        spec_changes={"model.connectome": conn},
        trial_weight_noise=0.10,
    )
