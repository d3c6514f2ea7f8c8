"""The compiled-model cache: hits, misses on changed inputs, and no silent use of a bad file."""

import dataclasses

import numpy as np
import pytest

from tpgmm_wbc.errors import InputError
from tpgmm_wbc.robots import ModelCache, ModelCacheError, load_definition, load_robot, model_cache
from tpgmm_wbc.robots.loading import _model_inputs
from tpgmm_wbc.robots.model_cache import MAGIC, cache_key, read_entry
from tpgmm_wbc.robots.source import read_source
from tpgmm_wbc.simulation import TargetSphere


def _same_model(a, b):
    return (
        a.nq == b.nq
        and a.nbody == b.nbody
        and np.array_equal(a.body_mass, b.body_mass)
        and np.array_equal(a.qpos0, b.qpos0)
        and np.array_equal(a.actuator_gainprm, b.actuator_gainprm)
    )


def test_second_load_hits_the_cache(tmp_path):
    cache = ModelCache(tmp_path)
    first = load_robot("planar_3link", cache=cache)
    assert not first.cache_hit
    second = load_robot("planar_3link", cache=cache)
    assert second.cache_hit
    assert _same_model(first.mj_model, second.mj_model)
    assert [p.suffix for p in tmp_path.iterdir()] == [".mjb"]  # one entry, no temporary left


def test_disabled_cache_writes_nothing(tmp_path):
    robot = load_robot("planar_3link", cache=ModelCache(tmp_path, enabled=False))
    assert not robot.cache_hit and not list(tmp_path.iterdir())


def test_changed_inputs_change_the_key():
    definition = load_definition("planar_3link")
    source = read_source(definition)
    base = cache_key(_model_inputs(definition, source, "fixed", ()))
    stiffer = dataclasses.replace(
        definition, default_gains=dataclasses.replace(definition.default_gains, armature=0.02)
    )
    assert cache_key(_model_inputs(stiffer, source, "fixed", ())) != base
    with_target = (TargetSphere("goal", (0.5, 0.0, 1.0)),)
    assert cache_key(_model_inputs(definition, source, "fixed", with_target)) != base
    moved = (TargetSphere("goal", (0.5, 0.0, 1.1)),)
    assert cache_key(_model_inputs(definition, source, "fixed", moved)) != cache_key(
        _model_inputs(definition, source, "fixed", with_target)
    )
    assert cache_key(_model_inputs(definition, source, "fixed", ())) == base  # deterministic


@pytest.mark.parametrize("damage", ["truncate", "flip", "foreign"])
def test_corrupt_entry_is_reported_and_rebuilt(tmp_path, damage):
    cache = ModelCache(tmp_path)
    reference = load_robot("planar_3link", cache=cache).mj_model
    (entry,) = tmp_path.iterdir()
    blob = bytearray(entry.read_bytes())
    if damage == "truncate":
        blob = blob[: len(blob) // 2]
    elif damage == "flip":
        blob[-100] ^= 0xFF
    else:
        blob = bytearray(b"not a model at all")
    entry.write_bytes(bytes(blob))
    with pytest.raises(ModelCacheError):
        read_entry(entry)
    with pytest.warns(UserWarning, match="unusable model cache entry"):
        rebuilt = load_robot("planar_3link", cache=cache)
    assert not rebuilt.cache_hit and _same_model(rebuilt.mj_model, reference)
    assert entry.read_bytes().startswith(MAGIC)
    assert load_robot("planar_3link", cache=cache).cache_hit  # the rewritten entry is good


def test_cache_folder_from_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("TPGMM_WBC_CACHE_DIR", str(tmp_path / "elsewhere"))
    load_robot("planar_3link")
    assert len(list((tmp_path / "elsewhere").glob("*.mjb"))) == 1


# ------------------------------------------------------- a bounded cache (issue 13, item 9)
def _entries(folder):
    return sorted(p.name for p in folder.glob("*.mjb"))


def _scene(x):
    return (TargetSphere("goal", (x, 0.0, 1.0)),)


def test_cache_keeps_its_bound_by_evicting_the_least_recently_used(tmp_path):
    probe = ModelCache(tmp_path / "probe")
    load_robot("planar_3link", scene=_scene(0.5), cache=probe)
    (entry,) = (tmp_path / "probe").glob("*.mjb")
    size = entry.stat().st_size
    folder = tmp_path / "cache"
    cache = ModelCache(folder, max_bytes=int(2.5 * size))  # room for two entries of this size
    assert cache.max_bytes == int(2.5 * size)
    load_robot("planar_3link", scene=_scene(0.5), cache=cache)
    a = _entries(folder)
    load_robot("planar_3link", scene=_scene(0.6), cache=cache)
    ab = _entries(folder)
    assert len(ab) == 2
    assert load_robot("planar_3link", scene=_scene(0.5), cache=cache).cache_hit  # a is now the most recent
    load_robot("planar_3link", scene=_scene(0.7), cache=cache)  # a third entry: b goes
    after = _entries(folder)
    assert len(after) == 2 and a[0] in after and (set(ab) - set(a)).isdisjoint(after)
    assert sum(p.stat().st_size for p in folder.glob("*.mjb")) <= cache.max_bytes
    assert load_robot("planar_3link", scene=_scene(0.5), cache=cache).cache_hit
    assert not list(folder.glob("*.tmp*")) and all(p.suffix == ".mjb" for p in folder.iterdir())


def test_an_entry_larger_than_the_bound_is_not_kept_and_says_so(tmp_path):
    cache = ModelCache(tmp_path, max_bytes=1000)
    with pytest.warns(UserWarning, match="bound"):
        robot = load_robot("planar_3link", cache=cache)
    assert not robot.cache_hit and not list(tmp_path.iterdir())


def test_the_bound_from_the_environment_and_its_default(tmp_path, monkeypatch):
    monkeypatch.delenv("TPGMM_WBC_CACHE_MAX_BYTES", raising=False)
    assert ModelCache(tmp_path).max_bytes == model_cache.DEFAULT_MAX_BYTES == 512 * 1024**2
    for text, value in (("1000", 1000), ("64M", 64 * 1024**2), ("2G", 2 * 1024**3), (" 3k ", 3072)):
        monkeypatch.setenv("TPGMM_WBC_CACHE_MAX_BYTES", text)
        assert ModelCache(tmp_path).max_bytes == value
    assert ModelCache(tmp_path, max_bytes=5).max_bytes == 5  # the argument wins
    for bad in ("lots", "-1", "1.5G", ""):
        monkeypatch.setenv("TPGMM_WBC_CACHE_MAX_BYTES", bad)
        with pytest.raises(InputError, match="TPGMM_WBC_CACHE_MAX_BYTES"):
            ModelCache(tmp_path)
    with pytest.raises(InputError, match="max_bytes"):
        ModelCache(tmp_path, max_bytes=True)


def test_an_entry_evicted_by_another_process_is_a_miss_not_an_error(tmp_path, monkeypatch):
    cache = ModelCache(tmp_path)
    load_robot("planar_3link", cache=cache)
    (entry,) = tmp_path.iterdir()
    real = model_cache.read_entry

    def evicted_meanwhile(path):
        path.unlink()
        return real(path)

    monkeypatch.setattr(model_cache, "read_entry", evicted_meanwhile)
    robot = load_robot("planar_3link", cache=cache)
    assert not robot.cache_hit and entry.exists()
