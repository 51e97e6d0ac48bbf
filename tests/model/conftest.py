"""Fixtures for the integrated model: the reference closed-loop set-up."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="session")
def reference_loop(reference_dir):
    """Adjusted Varshney connectome, the reference muscle map and the posterior run."""
    from modworm.body import Body
    from modworm.data import Connectome
    from modworm.feedback import ProprioceptiveFeedback
    from modworm.model import WormModel
    from modworm.muscle import MuscleMap, StaticMuscles
    from modworm.neural import NervousSystem

    c = Connectome.from_npz(reference_dir / "connectome_varshney_adjusted.npz")
    system = NervousSystem.from_connectome(c)
    mm = MuscleMap.from_npz(reference_dir / "muscle_map.npz").reorder(system.neurons)
    model = WormModel(
        nervous_system=system,
        muscle_map=mm,
        muscles=StaticMuscles(mm),
        body=Body(),
        feedback=ProprioceptiveFeedback(mm),
    )
    with np.load(reference_dir / "run_closed_loop_gentle_posterior_14s.npz") as z:
        ref = {k: z[k] for k in z.files}
    return model, ref
