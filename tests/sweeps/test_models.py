"""A sweep's learned models: a learning folder is complete or absent, and travels to a Ray
worker as bytes that unpack into the same files, once per machine."""

import pytest

from tpgmm_wbc.sweeps import models


def _learn(staging):
    (staging / "demonstration_0.npz").write_bytes(b"demo")
    (staging / "model.npz").write_bytes(b"model")
    return staging / "model.npz"


def test_a_learning_folder_is_complete_or_absent(tmp_path):
    folder = tmp_path / "models" / "abc"

    def fails(staging):
        (staging / "model.npz").write_bytes(b"half")
        raise RuntimeError("EM diverged")

    with pytest.raises(RuntimeError, match="EM diverged"):
        models.learn_into(folder, fails)
    assert not folder.exists() and list((tmp_path / "models").iterdir()) == []  # no staging left
    assert models.model_file(folder) is None

    model = models.learn_into(folder, _learn)
    assert model == folder / "model.npz" and models.model_file(folder) == model
    assert sorted(p.name for p in folder.iterdir()) == ["demonstration_0.npz", "learned.json", "model.npz"]


def test_a_bundle_unpacks_once_into_the_same_files(tmp_path):
    folder = tmp_path / "learned"
    models.learn_into(folder, _learn)
    bundle = models.pack(folder)
    assert (
        set(bundle) == {"demonstration_0.npz", "learned.json", "model.npz"} and models.model_name(bundle) == "model.npz"
    )
    model = models.unpack(bundle, tmp_path / "node")
    assert model.read_bytes() == b"model" and (model.parent / "demonstration_0.npz").read_bytes() == b"demo"
    stamp = model.stat().st_mtime_ns
    assert models.unpack(bundle, tmp_path / "node") == model and model.stat().st_mtime_ns == stamp  # not again
    other = dict(bundle, **{"model.npz": b"another model"})
    assert models.unpack(other, tmp_path / "node") != model  # another learning, another folder
