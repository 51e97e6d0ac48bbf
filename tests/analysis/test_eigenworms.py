"""Eigenworm projections and coefficients (docs/equations.md §9, Eq. 34)."""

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
    eigenworms,
    load_coefficients,
    load_eigenworm_basis,
    midline_angles,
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


def _write_v73_mat(path, name, array):
    """A MATLAB v7.3 file: HDF5 behind MATLAB's 128-byte header (arrays stored transposed)."""
    import h5py

    with h5py.File(path, "w", userblock_size=512) as h:
        h[name] = np.asarray(array).T
    header = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, HDF5 schema 1.00 ."
    header = header.ljust(116, b" ") + b"\x00" * 8 + b"\x00\x02IM"
    with open(path, "r+b") as f:
        f.write(header.ljust(512, b"\x00"))


def test_load_basis_from_mat_csv_txt_json(tmp_path):
    import json

    import scipy.io

    basis = _orthonormal_basis()
    scipy.io.savemat(tmp_path / "b.mat", {"eigenWorms": basis})
    np.testing.assert_allclose(load_eigenworm_basis(tmp_path / "b.mat"), basis)
    scipy.io.savemat(tmp_path / "two.mat", {"eigenWorms": basis, "other": basis[:, :2]})
    with pytest.raises(ModwormError, match="2 numeric arrays"):
        load_eigenworm_basis(tmp_path / "two.mat")
    np.testing.assert_allclose(
        load_eigenworm_basis(tmp_path / "two.mat", variable="other"), basis[:, :2]
    )
    with pytest.raises(ModwormError, match="no variable 'x'"):
        load_eigenworm_basis(tmp_path / "two.mat", variable="x")
    _write_v73_mat(tmp_path / "v73.mat", "eigenWorms", basis)
    np.testing.assert_allclose(load_eigenworm_basis(tmp_path / "v73.mat"), basis)
    np.savetxt(tmp_path / "b.csv", basis, delimiter=",", header="m1,m2,m3,m4,m5,m6,m7")
    np.testing.assert_allclose(load_eigenworm_basis(tmp_path / "b.csv", n_modes=3), basis[:, :3])
    np.savetxt(tmp_path / "b.txt", basis)
    np.testing.assert_allclose(load_eigenworm_basis(tmp_path / "b.txt"), basis)
    (tmp_path / "b.json").write_text(json.dumps(basis.tolist()))
    np.testing.assert_allclose(load_eigenworm_basis(tmp_path / "b.json"), basis)
    np.savetxt(tmp_path / "t.csv", basis.T, delimiter=",")
    with pytest.raises(ModwormError, match="transposed"):
        load_eigenworm_basis(tmp_path / "t.csv")
    (tmp_path / "bad.csv").write_text("a,b\nc,d\ne,f\n")
    with pytest.raises(ModwormError, match="not a table of numbers"):
        load_eigenworm_basis(tmp_path / "bad.csv")
    (tmp_path / "b.xyz").write_text("1")
    with pytest.raises(ModwormError, match="unknown file type"):
        load_eigenworm_basis(tmp_path / "b.xyz")


def test_load_reference_coefficients(tmp_path):
    import json

    c = np.array([0.3, 0.25, 0.15, 0.1, 0.1, 0.05, 0.05])
    np.save(tmp_path / "c.npy", c)
    np.savetxt(tmp_path / "row.csv", c[None, :], delimiter=",")
    np.savetxt(tmp_path / "col.csv", c[:, None], delimiter=",", header="coefficient")
    (tmp_path / "c.json").write_text(json.dumps({"coefficients": c.tolist(), "note": "N2"}))
    for name in ("c.npy", "row.csv", "col.csv", "c.json"):
        np.testing.assert_allclose(load_coefficients(tmp_path / name), c)
    np.save(tmp_path / "m.npy", np.ones((3, 7)))
    with pytest.raises(ModwormError, match="one vector"):
        load_coefficients(tmp_path / "m.npy")


def test_midline_angles_of_known_curves():
    # a straight midline with uneven point spacing: every angle is its direction
    s = np.r_[0, np.cumsum(np.linspace(0.5, 1.5, 30))]
    alpha = 0.7
    mx = (s * np.cos(alpha))[None, :].repeat(2, 0)
    my = (s * np.sin(alpha))[None, :].repeat(2, 0)
    np.testing.assert_allclose(midline_angles(mx, my, subtract_mean=False), alpha, atol=1e-12)
    np.testing.assert_allclose(midline_angles(mx, my), 0.0, atol=1e-12)
    # a circle arc of 1.5 turns: angles grow linearly along the arc and unwrap past π
    u = np.linspace(0, 3 * np.pi, 400)
    th = midline_angles(np.cos(u)[None, :], np.sin(u)[None, :], subtract_mean=False)[0]
    mid = (np.arange(48) + 0.5) * 3 * np.pi / 48
    np.testing.assert_allclose(th, mid + np.pi / 2, atol=1e-3)
    with pytest.raises(ModwormError, match="shape"):
        midline_angles(np.zeros((3, 5)), np.zeros((3, 4)))


def test_body_angles_along_the_midline_of_a_dataset(t_grid, wave_body, result_dataset):
    x, y = wave_body(1.0, t_grid)
    phi = 0.3 * np.sin(2 * np.pi * (np.arange(24)[None, :] / 12 - 0.5 * t_grid[:, None]))
    ds = result_dataset(t_grid, x, y, phi=phi)
    ds["midline_x"] = (("time", "midline_point"), x)
    ds["midline_y"] = (("time", "midline_point"), y)
    th = body_angles(ds, along="midline")
    np.testing.assert_allclose(th, midline_angles(x, y))
    assert th.shape == (t_grid.size, 48)
    with pytest.raises(ModwormError, match="needs a result Dataset"):
        body_angles(phi, along="midline")
    basis = _orthonormal_basis()
    c = eigenworm_coefficients(ds, basis, t0_s=1.0, along="midline")
    assert c.shape == (7,) and c.sum() == pytest.approx(1.0)


def test_eigenworms_coefficients_error_and_pca(tmp_path):
    basis = _orthonormal_basis()
    t = np.arange(0, 12, 0.01)
    amps = np.array([3.0, 2.0, 1.0, 0.5, 0.25, 0.2, 0.05])
    freqs = np.array([0.5, 0.5, 1.0, 1.5, 2.0, 1.0, 3.0])
    a, post = _postures(basis, t, amps, freqs)
    ref = np.array([0.3, 0.25, 0.15, 0.1, 0.1, 0.05, 0.05])
    np.save(tmp_path / "basis.npy", basis)
    np.savetxt(tmp_path / "ref.csv", ref, delimiter=",")
    ew = eigenworms(post, t, basis=tmp_path / "basis.npy", reference=tmp_path / "ref.csv",
                    discard_s=2.0)  # fmt: skip
    keep = t >= 2.0
    norms = np.linalg.norm(a[keep], axis=0)
    np.testing.assert_allclose(ew.coefficients, norms / norms.sum(), atol=1e-12)
    assert ew.error == pytest.approx(np.mean(np.abs(ew.coefficients - ref)))
    assert ew.basis_source == "basis.npy" and ew.time_s[0] == pytest.approx(2.0)
    np.testing.assert_allclose(ew.variance_explained.sum(), 1.0, atol=1e-9)  # in the span
    assert ew.summary()["error"] == pytest.approx(ew.error)
    few = eigenworms(post, t, basis=basis, n_modes=4)
    assert few.coefficients.shape == (4,) and few.error is None
    with pytest.raises(ModwormError, match="7 reference coefficients for 4 modes"):
        eigenworms(post, t, basis=basis, n_modes=4, reference=ref)
    pca = eigenworms(post, t, n_modes=3)
    assert pca.basis_source == "pca" and pca.basis.shape == (48, 3)
    assert np.all(np.diff(pca.variance_explained) <= 0)


def test_travelling_wave_coefficients_equal_the_sampled_pipeline():
    """The closed form equals eigenworm_coefficients of a sampled travelling wave over
    whole periods, for either direction, any amplitude and any orientation."""
    from modworm.analysis import travelling_wave_coefficients

    basis = _orthonormal_basis()
    s = np.linspace(0.0, 1.0, 48)
    t = np.arange(0.0, 6.0, 0.01)  # 4 whole periods of 1.5 s
    for lam, sign, amp in ((0.65, 1, 0.8), (1.5, -1, 0.2)):
        phi = 0.3 + amp * np.cos(2 * np.pi * (s[None, :] / lam - sign * t[:, None] / 1.5))
        sampled = eigenworm_coefficients(phi, basis, t)
        exact = travelling_wave_coefficients(basis, wavelength_bl=lam)
        np.testing.assert_allclose(exact, sampled, rtol=0, atol=1e-12)
        assert exact.sum() == pytest.approx(1.0)
    with pytest.raises(ModwormError, match="wavelength_bl"):
        travelling_wave_coefficients(basis, wavelength_bl=0.0)
    with pytest.raises(ModwormError, match="48"):
        travelling_wave_coefficients(basis.T)
