"""The compiled kernels' cache (tpgmm_wbc.compiled): keyed by every kernel module, so an edit
of a module called by another module's kernel cannot leave stale machine code behind; and the
free cores a parallel kernel takes."""

import os
import time

import numba
import numpy as np
import pytest

from tpgmm_wbc import compiled


def test_the_key_follows_every_kernel_source(tmp_path):
    first, second = tmp_path / "a_kernels.py", tmp_path / "b_kernels.py"
    first.write_text("import numba\n")
    second.write_text("import numba\n")
    sources = [first, second]
    key = compiled.cache_key(sources)
    assert compiled.cache_key(sources) == key  # stable
    second.write_text("import numba  # edited\n")  # the callee's module changes
    edited = compiled.cache_key(sources)
    assert edited != key
    stamp = time.time_ns() + 10**9
    os.utime(first, ns=(stamp, stamp))  # same content, new time (a checkout)
    assert compiled.cache_key(sources) not in (key, edited)


def test_the_package_kernel_modules_are_keyed():
    names = {p.name for p in compiled.kernel_sources()}
    # a kernel module and the module whose kernels it calls, and the decorator itself
    assert {"objective_kernels.py", "se3_kernels.py", "kinematics_kernels.py", "compiled.py"} <= names
    assert "checks.py" not in names
    assert {
        "weight_kernels.py",
        "bounds_kernels.py",
    } <= names  # kernels through the decorator only  # a module without numba does not invalidate the cache


_BEFORE = numba.config.CACHE_DIR


@compiled.kernel  # at module level: numba caches no closures
def twice(x):
    return 2.0 * x


def test_a_kernel_is_cached_in_the_keyed_folder_and_the_setting_restored():
    folder = compiled.cache_folder()
    assert numba.config.CACHE_DIR == _BEFORE
    assert twice(np.ones(2)).tolist() == [2.0, 2.0]
    if folder is not None:
        assert any(name.startswith("test_compiled.twice") for _, _, files in os.walk(folder) for name in files)


def test_a_user_cache_folder_is_respected(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert compiled.cache_folder.__wrapped__() is None
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    folder = compiled.cache_folder.__wrapped__()
    assert folder is not None and folder.startswith(str(tmp_path / "cache" / "tpgmm-wbc" / "numba"))


def test_making_a_new_cache_folder_removes_stale_ones(tmp_path):
    stale, recent, new = (tmp_path / name for name in ("stale", "recent", "new"))
    for folder in (stale, recent, new):
        folder.mkdir()
        (folder / "kernel.nbi").write_text("x")
    old = time.time() - 2 * compiled.STALE_AFTER
    os.utime(stale, (old, old))
    compiled._remove_stale(tmp_path, keep=new)
    assert not stale.exists() and recent.exists() and new.exists()


@pytest.mark.parametrize(
    ("load", "cores", "expected"),
    [(1.0, 2, 2), (1.4, 2, 2), (1.6, 2, 1), (2.0, 2, 1), (0.0, 2, 2), (9.0, 2, 1), (2.0, 4, 3)],
)
def test_free_cores_leave_out_the_busy_ones(load, cores, expected):
    """round(cores + 1 - load) between 1 and the cores: the caller's own busy thread is one
    of the load, another busy process takes a core."""
    assert compiled.free_cores(lambda: (load, load, load), cores) == expected


def test_free_cores_without_a_load_average_is_one():
    def unavailable():
        raise OSError("no load average")

    assert compiled.free_cores(unavailable, 8) == 1
