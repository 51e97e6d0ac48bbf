"""Eigenworm projections and coefficients (MODEL.md §9, Eq. 34)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from modworm._errors import ModwormError
from modworm.analysis import (
    body_angles,
    eigenworm_basis_pca,
    eigenworm_coefficients,
    eigenworm_error,
    eigenworm_projections,
    load_eigenworm_basis,
)


def _orthonormal_basis(k=7, seed=0):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(48, k))
    a -= a.mean(axis=0)  # zero-mean columns, like published eigenworms
    q, _ = np.linalg.qr(a)
    return q


def _postures(basis, t, amps, freqs):
    a = np.stack([c * np.sin(2 * np.pi * f * t) for c, f in zip(amps, freqs, strict=True)], 1)
    return a, a @ basis.T + 0.3  # plus a rotation of the whole body


def test_body_angles_interpolation():
    phi = 0.2 + 0.05 * np.arange(24)[None, :].repeat(3, axis=0)
    th = body_angles(phi, subtract_mean=False)
    np.testing.assert_allclose(th[0], 0.2 + 0.05 * np.linspace(0, 23, 48), atol=1e-14)
    centred = body_angles(phi)
    np.testing.assert_allclose(centred.mean(axis=1), 0.0, atol=1e-14)
    np.testing.assert_allclose(body_angles(centred), centred, atol=1e-14)  # 48 → 48 identity
    arc = body_angles(phi, along="arc_length", subtract_mean=False)
    assert arc.shape == (3, 48)
    assert arc[0, 0] == pytest.approx(0.2) and arc[0, -1] == pytest.approx(0.2 + 0.05 * 23)


def test_projections_and_coefficients_recover_known_modes():
    basis = _orthonormal_basis()
    t = np.arange(0, 10, 0.01)
    amps = np.array([3.0, 2.0, 1.0, 0.5, 0.25, 0.0, 0.1])
    freqs = np.array([0.5, 0.5, 1.0, 1.5, 2.0, 1.0, 3.0])
    a, post = _postures(basis, t, amps, freqs)
    proj = eigenworm_projections(post, basis)
    np.testing.assert_allclose(proj, a, atol=1e-12)
    c = eigenworm_coefficients(post, basis)
    np.testing.assert_allclose(c, amps / amps.sum(), atol=1e-12)
    assert c.sum() == pytest.approx(1.0)
    cw = eigenworm_coefficients(post, basis, t, t0_s=2.0, t1_s=4.0)
    assert cw.shape == (7,)


def test_eigenworm_error():
    a = np.array([0.5, 0.3, 0.2])
    b = np.array([0.4, 0.4, 0.2])
    assert eigenworm_error(a, b) == pytest.approx(0.2 / 3)
    assert eigenworm_error(a, a) == 0.0
    with pytest.raises(ModwormError, match="same length"):
        eigenworm_error(a, b[:2])


def test_pca_basis_spans_the_generating_modes():
    basis = _orthonormal_basis(3, seed=2)
    t = np.arange(0, 20, 0.01)
    _, post = _postures(basis, t, [3.0, 1.5, 0.5], [0.5, 0.7, 1.1])
    pca = eigenworm_basis_pca(post, n_modes=3)
    assert pca.shape == (48, 3)
    np.testing.assert_allclose(pca.T @ pca, np.eye(3), atol=1e-12)
    overlap = np.abs(pca.T @ basis)
    np.testing.assert_allclose(np.diag(overlap), 1.0, atol=1e-6)


def test_load_basis_from_file(tmp_path):
    basis = _orthonormal_basis()
    p = tmp_path / "b.npy"
    np.save(p, basis)
    np.testing.assert_array_equal(load_eigenworm_basis(p), basis)
    assert load_eigenworm_basis(p, n_modes=4).shape == (48, 4)
    np.save(tmp_path / "t.npy", basis.T)
    with pytest.raises(ModwormError, match="transposed"):
        load_eigenworm_basis(tmp_path / "t.npy")
    np.save(tmp_path / "s.npy", basis[:40])
    with pytest.raises(ModwormError, match=r"\(48, K\)"):
        load_eigenworm_basis(tmp_path / "s.npy")
    np.save(tmp_path / "o.npy", np.array([None, 1], dtype=object), allow_pickle=True)
    with pytest.raises(ModwormError, match="pickle"):
        load_eigenworm_basis(tmp_path / "o.npy")
    np.savez(tmp_path / "z.npz", b=basis)
    with pytest.raises(ModwormError, match=".npz"):
        load_eigenworm_basis(tmp_path / "z.npz")
    with pytest.raises(ModwormError, match="does not exist"):
        load_eigenworm_basis(tmp_path / "missing.npy")
    bad = basis.copy()
    bad[0, 0] = np.nan
    np.save(tmp_path / "n.npy", bad)
    with pytest.raises(ModwormError, match="non-finite"):
        load_eigenworm_basis(tmp_path / "n.npy")


def test_dataset_input(t_grid, wave_body, result_dataset):
    basis = _orthonormal_basis()
    x, y = wave_body(1.0, t_grid)
    phi = 0.3 * np.sin(2 * np.pi * (np.arange(24)[None, :] / 12 - 0.5 * t_grid[:, None]))
    ds = result_dataset(t_grid, x, y, phi=phi)
    proj = eigenworm_projections(ds, basis)
    assert isinstance(proj, xr.DataArray) and proj.dims == ("time", "mode")
    np.testing.assert_allclose(proj.values, eigenworm_projections(phi, basis))
    np.testing.assert_allclose(
        eigenworm_coefficients(ds, basis, t0_s=1.0),
        eigenworm_coefficients(phi, basis, t_grid, t0_s=1.0),
    )


@pytest.mark.regression
def test_reference_basis(reference_dir):
    basis = load_eigenworm_basis(reference_dir / "eigenworms_48x7.npy")
    assert basis.shape == (48, 7)
    np.testing.assert_allclose(basis.T @ basis, np.eye(7), atol=1e-10)
    z = np.load(reference_dir / "run_closed_loop_gentle_posterior_14s.npz", allow_pickle=False)
    c = eigenworm_coefficients(z["phi"], basis, z["t"], t0_s=1.0)
    assert c.shape == (7,) and c.sum() == pytest.approx(1.0) and np.all(c >= 0)
    # postures built from the reference modes are recovered exactly
    t = np.arange(0, 5, 0.01)
    a = np.stack([np.sin(2 * np.pi * (k + 1) * 0.3 * t) * (7 - k) for k in range(7)], 1)
    np.testing.assert_allclose(eigenworm_projections(a @ basis.T, basis), a, atol=1e-10)
