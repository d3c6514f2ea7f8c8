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


# ------------------------------------------------- malformed files (issue 13, item 4)
def _tpgmm(n_frames=3, n_components=2, dim=2):
    rng = np.random.default_rng(0)
    means = [rng.normal(size=(n_components, dim)) for _ in range(n_frames)]
    covariances = [np.stack([np.eye(dim)] * n_components) for _ in range(n_frames)]
    return TPGMM(np.full(n_components, 1.0 / n_components), means, covariances)


def _rewrite(source, target, mutate, kind="tpgmm"):
    """Copy an archive with its arrays and header changed by ``mutate(arrays, header)``."""
    arrays, header = storage.read_archive(source, kind)
    mutate(arrays, header)
    arrays[storage.HEADER_KEY] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez(target, **arrays)
    return target


def _no_pickle_advice(message):
    return "pickle" not in message and "allow_pickle" not in message


def test_npy_file_renamed_npz_is_a_format_error(tmp_path):
    path = tmp_path / "array.npz"
    with open(path, "wb") as stream:
        np.save(stream, np.zeros(3))
    for load in (storage.load_model, storage.load_dataset):
        with pytest.raises(FileFormatError) as info:
            load(path)
        assert str(path) in str(info.value) and ".npy" in info.value.problem, str(info.value)


@pytest.mark.parametrize("content", [b"hello world\n", b"", b"\x80\x04K\x01.", b"PK\x03\x04 not really a zip"])
def test_foreign_bytes_renamed_npz_get_no_pickle_advice(tmp_path, content):
    path = tmp_path / "notes.npz"
    path.write_bytes(content)
    with pytest.raises(FileFormatError) as info:
        storage.load_model(path)
    assert str(path) in str(info.value) and "expected" in info.value.problem, str(info.value)
    assert _no_pickle_advice(str(info.value)), str(info.value)


def test_object_array_in_an_archive_gets_no_pickle_advice(tmp_path):
    path = tmp_path / "objects.npz"
    np.savez(path, priors=np.array([{"a": 1}], dtype=object), __header__=np.zeros(2, dtype=np.uint8))
    with pytest.raises(FileFormatError) as info:
        storage.load_model(path)
    assert "priors" in info.value.problem and _no_pickle_advice(str(info.value)), str(info.value)


def test_member_that_is_not_a_numpy_array_is_a_format_error(tmp_path):
    path = storage.save_model(tmp_path / "m.npz", _tpgmm())
    with zipfile.ZipFile(path, "a") as archive:
        archive.writestr("readme.txt", "not an array")
    with pytest.raises(FileFormatError, match="readme.txt"):
        storage.load_model(path)


@pytest.mark.parametrize("metadata", ["drop", [1, 2], "text", None, 3])
@pytest.mark.parametrize("kind", ["tpgmm", "gmm", "dataset"])
def test_header_without_a_metadata_mapping_is_a_format_error(tmp_path, dataset, kind, metadata):
    if kind == "dataset":
        path = storage.save_dataset(tmp_path / "d.npz", dataset)
    elif kind == "gmm":
        path = storage.save_model(tmp_path / "g.npz", GMM.fit(dataset.data(), 2))
    else:
        path = storage.save_model(tmp_path / "m.npz", _tpgmm())

    def mutate(arrays, header):
        if metadata == "drop":
            del header["metadata"]
        else:
            header["metadata"] = metadata

    bad = _rewrite(path, tmp_path / "bad.npz", mutate, kind)
    with pytest.raises(FileFormatError) as info:
        storage.load_dataset(bad) if kind == "dataset" else storage.load_model(bad, kind)
    assert str(bad) in str(info.value) and "metadata" in info.value.problem, str(info.value)


@pytest.mark.parametrize(
    "change, problem",
    [
        ({"n_frames": 2}, "n_frames"),  # the third frame's arrays would be dropped
        ({"n_frames": 4}, "means_3"),
        ({"n_components": 3}, "n_components"),
        ({"dims": [2, 2, 3]}, "dims"),
        ({"dims": [2, 2]}, "dims"),
    ],
)
def test_tpgmm_header_disagreeing_with_the_arrays_is_refused(tmp_path, change, problem):
    path = storage.save_model(tmp_path / "m.npz", _tpgmm())
    bad = _rewrite(path, tmp_path / "bad.npz", lambda arrays, header: header["metadata"].update(change))
    with pytest.raises(FileFormatError) as info:
        storage.load_model(bad)
    assert problem in info.value.problem, str(info.value)


def test_arrays_the_header_does_not_name_are_refused(tmp_path, dataset):
    path = storage.save_model(tmp_path / "m.npz", _tpgmm())
    extra = _rewrite(path, tmp_path / "extra.npz", lambda arrays, header: arrays.update(extra=np.zeros(2)))
    with pytest.raises(FileFormatError, match="extra"):
        storage.load_model(extra)
    gmm = storage.save_model(tmp_path / "g.npz", GMM.fit(dataset.data(), 2))
    bad = _rewrite(gmm, tmp_path / "g3.npz", lambda arrays, header: header["metadata"].update(n_components=3), "gmm")
    with pytest.raises(FileFormatError, match="n_components"):
        storage.load_model(bad, "gmm")
    demos = storage.save_dataset(tmp_path / "d.npz", dataset)

    def forget_last(arrays, header):
        header["metadata"]["demonstrations"].pop()

    fewer = _rewrite(demos, tmp_path / "fewer.npz", forget_last, "dataset")
    with pytest.raises(FileFormatError, match="d3_time"):
        storage.load_dataset(fewer)


@pytest.mark.parametrize(
    "where, key",
    [("header", "version"), ("metadata", "n_frames"), ("metadata", "n_components")],  # JSON true
)
def test_booleans_are_not_integers_in_headers(tmp_path, where, key):
    path = storage.save_model(tmp_path / "m.npz", _tpgmm(n_frames=1, n_components=1))

    def mutate(arrays, header):
        (header if where == "header" else header["metadata"])[key] = True

    bad = _rewrite(path, tmp_path / "bad.npz", mutate)
    with pytest.raises(FileFormatError) as info:
        storage.load_model(bad)
    assert key in info.value.problem and "got true" in info.value.problem, str(info.value)


@pytest.mark.parametrize(
    "mutate, problem",
    [
        (lambda meta: meta["demonstrations"][0].update(frames="two"), "frames"),
        (lambda meta: meta["demonstrations"][0]["frames"][0].update(pinv_given="yes"), "pinv_given"),
        (lambda meta: meta["demonstrations"][0].update(has_local=1), "has_local"),
        (lambda meta: meta["demonstrations"][0]["frames"][0].update(name=7), "name"),
        (lambda meta: meta["demonstrations"].__setitem__(0, "demo"), "demonstrations[0]"),
        (lambda meta: meta.update(dataset=[1]), "dataset"),
    ],
)
def test_dataset_header_of_the_wrong_types_is_refused(tmp_path, dataset, mutate, problem):
    path = storage.save_dataset(tmp_path / "d.npz", dataset)
    bad = _rewrite(path, tmp_path / "bad.npz", lambda arrays, header: mutate(header["metadata"]), "dataset")
    with pytest.raises(FileFormatError) as info:
        storage.load_dataset(bad)
    assert problem in info.value.problem, str(info.value)


def test_metadata_cannot_contradict_the_model_structure(tmp_path):
    model = _tpgmm()
    with pytest.raises(InputError, match="n_frames"):
        storage.save_model(tmp_path / "m.npz", model, metadata={"n_frames": 1})
    # the same values (e.g. metadata read back from a file) are fine
    path = storage.save_model(tmp_path / "m.npz", model)
    _, header = storage.read_archive(path, "tpgmm")
    again = storage.save_model(tmp_path / "again.npz", model, metadata=header["metadata"])
    assert storage.load_model(again).n_frames == 3
