"""Files: exact round trips, atomic writes, and clear errors for bad files."""

import json
import zipfile

import numpy as np
import pytest

from tpgmm_wbc.errors import FileFormatError, InputError, ShapeError
from tpgmm_wbc.learning import storage
from tpgmm_wbc.learning.demonstration import Demonstration
from tpgmm_wbc.learning.gmm import GMM
from tpgmm_wbc.learning.task_parameters import TaskParameters
from tpgmm_wbc.learning.tpgmm import TPGMM
from tpgmm_wbc.scenarios.two_frames import make_demonstrations


@pytest.fixture(scope="module")
def dataset():
    ds = make_demonstrations(n_demos=3, n_steps=50)
    # One demonstration with directly given local data and a computed pseudo-inverse.
    demo = ds[0]
    frames = [TaskParameters(f.A, f.b, name=f.name) for f in demo.frames]
    ds.demonstrations.append(Demonstration(demo.time, demo.data, frames, demo.local_data(), {"source": "copy"}))
    return ds


def test_dataset_round_trip_is_exact(tmp_path, dataset):
    path = storage.save_dataset(tmp_path / "demos.npz", dataset)
    loaded = storage.load_dataset(path)
    assert len(loaded) == len(dataset) and loaded.metadata == dataset.metadata
    for a, b in zip(dataset, loaded):
        np.testing.assert_array_equal(a.time, b.time)
        np.testing.assert_array_equal(a.data, b.data)
        assert a.metadata == b.metadata
        for fa, fb in zip(a.frames, b.frames):
            assert fa.name == fb.name
            np.testing.assert_array_equal(fa.A, fb.A)
            np.testing.assert_array_equal(fa.b, fb.b)
            np.testing.assert_array_equal(fa.A_pinv, fb.A_pinv)
        for xa, xb in zip(a.local_data(), b.local_data()):
            np.testing.assert_array_equal(xa, xb)


def test_model_round_trips_are_exact(tmp_path, dataset):
    tp = TPGMM.fit(dataset.local_data(), 3, reg=1e-4)
    loaded = storage.load_model(storage.save_model(tmp_path / "m.npz", tp))
    np.testing.assert_array_equal(loaded.priors, tp.priors)
    for j in range(2):
        np.testing.assert_array_equal(loaded.means[j], tp.means[j])
        np.testing.assert_array_equal(loaded.covariances[j], tp.covariances[j])
    gmm = GMM.fit(dataset.data(), 3)
    loaded = storage.load_model(storage.save_model(tmp_path / "g.npz", gmm), kind="gmm")
    np.testing.assert_array_equal(loaded.covariances, gmm.covariances)


def test_truncated_file_raises(tmp_path, dataset):
    path = storage.save_dataset(tmp_path / "demos.npz", dataset)
    content = path.read_bytes()
    path.write_bytes(content[: len(content) // 2])
    with pytest.raises(FileFormatError, match="truncated"):
        storage.load_dataset(path)


def test_foreign_files_raise(tmp_path):
    plain = tmp_path / "plain.npz"
    np.savez(plain, x=np.zeros(3))
    with pytest.raises(FileFormatError, match="no tpgmm-wbc header"):
        storage.load_dataset(plain)
    text = tmp_path / "notes.npz"
    text.write_text("hello")
    with pytest.raises(FileFormatError, match="not a readable"):
        storage.load_model(text)
    with pytest.raises(FileFormatError, match="no such file"):
        storage.load_model(tmp_path / "missing.npz")


def test_wrong_kind_and_newer_version_raise(tmp_path, dataset):
    path = storage.save_dataset(tmp_path / "demos.npz", dataset)
    with pytest.raises(FileFormatError, match="holds a 'dataset', expected a 'tpgmm'"):
        storage.load_model(path)
    arrays, header = storage.read_archive(path, "dataset")
    header["version"] = storage.VERSIONS["dataset"] + 1
    arrays[storage.HEADER_KEY] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    newer = tmp_path / "newer.npz"
    np.savez(newer, **arrays)
    with pytest.raises(FileFormatError, match="newer than this library"):
        storage.load_dataset(newer)


def test_failed_write_leaves_the_old_file_intact(tmp_path, dataset):
    path = storage.save_dataset(tmp_path / "demos.npz", dataset)
    before = path.read_bytes()

    class Exploding:
        def __array__(self, dtype=None, copy=None):
            raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        storage.write_archive(path, "dataset", {"a": np.zeros(3), "b": Exploding()})
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demos.npz"]
    assert zipfile.is_zipfile(path)


def test_bad_containers_raise_named_errors(dataset):
    demo = dataset[0]
    with pytest.raises(InputError, match="time"):
        Demonstration(demo.time[::-1], demo.data, demo.frames)
    with pytest.raises(ShapeError, match=r"frames\[0\]"):
        Demonstration(demo.time[:-1], demo.data[:-1], demo.frames)
    with pytest.raises(InputError, match="metadata"):
        Demonstration(demo.time, demo.data, demo.frames, metadata={"f": object()})
    with pytest.raises(ShapeError, match=r"local\[0\]"):
        Demonstration(demo.time, demo.data, demo.frames, [np.zeros((3, 3)), np.zeros((3, 3))])


def test_written_files_get_the_usual_permissions(tmp_path, dataset):
    import os

    path = storage.save_dataset(tmp_path / "demos.npz", dataset)
    mask = os.umask(0)
    os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask
