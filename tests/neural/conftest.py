"""Fixtures of the nervous-system module tests: the authors' adjusted connectomes."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def varshney(reference_dir):
    """The authors' adjusted Varshney 2011 connectome (base model)."""
    from modworm.data import Connectome

    return Connectome.from_npz(reference_dir / "connectome_varshney_adjusted.npz")


@pytest.fixture(scope="session")
def cook(reference_dir):
    """The authors' adjusted Cook 2019 connectome."""
    from modworm.data import Connectome

    return Connectome.from_npz(reference_dir / "connectome_cook_adjusted.npz")
