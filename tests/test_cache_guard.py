"""vfix._cache: compiled-kernel caches are dropped when any source file of the package changes
(numba checks a cached function against its own file only, not its callees')."""

from __future__ import annotations

import os

from vfix._cache import STAMP_NAME, invalidate_stale_caches, source_fingerprint


def _tree(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub" / "__pycache__").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "kernels.py").write_text("x = 1\n")
    (pkg / "sub" / "caller.py").write_text("y = 2\n")
    cache = pkg / "sub" / "__pycache__"
    for name in ("caller.f-1.py311.nbi", "caller.f-1.py311.1.nbc", "caller.cpython-311.pyc"):
        (cache / name).write_bytes(b"0")
    return pkg, cache


def test_an_unstamped_cache_is_dropped_once_then_kept(tmp_path):
    pkg, cache = _tree(tmp_path)
    assert invalidate_stale_caches(pkg) == 2  # files of unknown vintage: the .nbi and .nbc
    assert sorted(os.listdir(cache)) == sorted(["caller.cpython-311.pyc", STAMP_NAME])
    (cache / "caller.f-1.py311.nbi").write_bytes(b"1")  # numba compiles and caches again
    assert invalidate_stale_caches(pkg) == 0  # nothing changed: the cache stays
    assert (cache / "caller.f-1.py311.nbi").exists()


def test_a_change_in_another_file_of_the_package_drops_the_cache(tmp_path):
    pkg, cache = _tree(tmp_path)
    invalidate_stale_caches(pkg)
    (cache / "caller.f-1.py311.nbi").write_bytes(b"1")
    before = source_fingerprint(pkg)
    kernels = pkg / "sub" / "kernels.py"
    kernels.write_text("x = 10\n")  # the callee's file: size and mtime change
    st = os.stat(kernels)
    os.utime(kernels, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    assert source_fingerprint(pkg) != before
    assert invalidate_stale_caches(pkg) == 1
    assert not (cache / "caller.f-1.py311.nbi").exists()
    assert (cache / "caller.cpython-311.pyc").exists()  # Python's own files are not touched


def test_a_missing_cache_directory_gets_its_stamp_so_the_first_compile_is_kept(tmp_path):
    pkg, _cache = _tree(tmp_path)
    (pkg / "other").mkdir()
    (pkg / "other" / "m.py").write_text("")
    invalidate_stale_caches(pkg)
    fresh = pkg / "other" / "__pycache__"
    assert (fresh / STAMP_NAME).read_text().strip() == source_fingerprint(pkg)
    (fresh / "m.g-1.py311.nbi").write_bytes(b"0")  # the first compile after that
    assert invalidate_stale_caches(pkg) == 0


def _in_tree_caches(monkeypatch):
    """numba's in-tree cache (``__pycache__`` beside the sources), whatever the environment."""
    from numba.core import config

    monkeypatch.setattr(config, "CACHE_DIR", "")


def test_the_measured_compile_seconds_survive_a_dropped_cache(tmp_path, monkeypatch):
    from vfix import _cache

    _in_tree_caches(monkeypatch)
    pkg, _ = _tree(tmp_path)
    assert _cache.compile_seconds("run paper-ex4", pkg) is None  # nothing measured yet
    _cache.record_compile_seconds("run paper-ex4", 117.26, pkg)
    _cache.record_compile_seconds("run table1", 71.0, pkg)
    assert _cache.compile_seconds("run paper-ex4", pkg) == 117.3
    assert _cache.compile_seconds("run table1", pkg) == 71.0
    assert (pkg / "__pycache__" / _cache.SECONDS_NAME).exists()
    (pkg / "__init__.py").write_text("z = 3\n")  # a source change drops the compiled files
    invalidate_stale_caches(pkg)
    assert _cache.compile_seconds("run paper-ex4", pkg) == 117.3  # the figure is kept


def test_a_cache_without_compiled_law_kernels_is_cold(tmp_path, monkeypatch):
    from vfix import _cache

    _in_tree_caches(monkeypatch)
    pkg, _ = _tree(tmp_path)
    assert _cache.cache_is_cold(pkg)  # no control/ cache at all
    cache = pkg / "control" / "__pycache__"
    cache.mkdir(parents=True)
    (cache / "law_kernels.nb_law_step-1.py311.nbc").write_bytes(b"0")  # data without index
    assert _cache.cache_is_cold(pkg)
    (cache / "law_kernels.nb_law_step-1.py311.nbi").write_bytes(b"0")
    assert not _cache.cache_is_cold(pkg)
