"""The on-disk cache of parsed data, and the error when cect is missing."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from modworm._errors import ModwormError
from modworm.data import _cect, catalogue, cook2019_muscle_counts, load_connectome
from modworm.data._sources import _clear_memory_caches


@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    """An empty cache folder and no parsed data in memory (restored afterwards)."""
    monkeypatch.setenv("MODWORM_CACHE_DIR", str(tmp_path))
    _clear_memory_caches()
    yield tmp_path
    _clear_memory_caches()


def _fail(*args, **kwargs):
    raise AssertionError("cect's files were parsed although a cache file exists")


def _load_all():
    c = load_connectome("varshney2011")
    k = load_connectome("cook2019")
    m = cook2019_muscle_counts()
    return catalogue(), c, k, m


def test_second_load_uses_the_cache(fresh_cache, monkeypatch):
    cat1, c1, k1, m1 = _load_all()
    files = sorted(p.name.split("-")[0] for p in fresh_cache.glob("*.npz"))
    assert files == ["catalogue", "cook2019", "varshney2011"]
    _clear_memory_caches()
    for parser in ("read_dataset_json", "read_db_dump", "read_neuron_tables", "read_nml_locations"):
        monkeypatch.setattr(_cect, parser, _fail)
    cat2, c2, k2, m2 = _load_all()
    assert cat2 is not cat1 and cat2.names == cat1.names and cat2.group == cat1.group
    np.testing.assert_array_equal(cat2.inhibitory, cat1.inhibitory)
    np.testing.assert_array_equal(cat2.position_um, cat1.position_um)
    np.testing.assert_array_equal(c2.syn, c1.syn)
    np.testing.assert_array_equal(k2.gap, k1.gap)
    np.testing.assert_array_equal(m2.counts, m1.counts)


def test_memory_cache_returns_the_same_object(fresh_cache):
    assert load_connectome() is load_connectome("varshney2011")
    assert catalogue() is catalogue()


def test_corrupt_cache_file_is_rebuilt(fresh_cache):
    ref = load_connectome("varshney2011")
    (path,) = fresh_cache.glob("varshney2011-*.npz")
    path.write_bytes(b"not a zip file")
    _clear_memory_caches()
    again = load_connectome("varshney2011")
    np.testing.assert_array_equal(again.syn, ref.syn)
    with np.load(path, allow_pickle=False) as z:  # rewritten, readable again
        assert "syn" in z.files


def test_cache_key_depends_on_source_file(fresh_cache, tmp_path_factory):
    from modworm.data._cache import cache_key

    src = tmp_path_factory.mktemp("src") / "f.json"
    src.write_text("1")
    k1 = cache_key("x", [src])
    src.write_text("12")
    assert cache_key("x", [src]) != k1


def test_missing_cect_says_how_to_install(monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "cect" else real(name, *a)
    )
    with pytest.raises(ModwormError, match=r"pip install --no-deps cect==0\.3\.5"):
        _cect.cect_dir()


def test_cache_file_without_key_or_arrays_is_rebuilt(fresh_cache):
    ref = load_connectome("cook2019")
    (path,) = fresh_cache.glob("cook2019-*.npz")
    np.savez(path, junk=np.zeros(3))
    _clear_memory_caches()
    np.testing.assert_array_equal(load_connectome("cook2019").gap, ref.gap)
    with np.load(path, allow_pickle=False) as z:
        assert "muscle_counts" in z.files
