"""Bimanual recording files: a header without its metadata mapping, or arrays that are not
real numbers, are refused with FileFormatError (issue 13, item 4)."""

import json

import numpy as np
import pytest

from tpgmm_wbc.errors import FileFormatError
from tpgmm_wbc.learning.storage import HEADER_KEY, read_archive
from tpgmm_wbc.skills.bimanual.recording import KIND, BimanualRecording


def _recording(n: int = 5) -> BimanualRecording:
    quaternions = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    return BimanualRecording(
        time=np.linspace(0.0, 0.04, n),
        left_position=np.zeros((n, 3)),
        left_orientation=quaternions,
        right_position=np.ones((n, 3)),
        right_orientation=quaternions,
        q=np.zeros((n, 2)),
        v=np.zeros((n, 2)),
        object_position=np.zeros(3),
        object_orientation=np.array([1.0, 0.0, 0.0, 0.0]),
        metadata={"robot": "talos"},
    )


def _rewrite(path, change):
    arrays, header = read_archive(path, KIND)
    change(arrays, header)
    arrays[HEADER_KEY] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez(path, **arrays)
    return path


def test_round_trip(tmp_path):
    loaded = BimanualRecording.load(_recording().save(tmp_path / "r.npz"))
    assert loaded.metadata == {"robot": "talos"} and loaded.q.shape == (5, 2)


@pytest.mark.parametrize("metadata", ["drop", ["robot"], None])
def test_header_without_a_metadata_mapping_is_refused(tmp_path, metadata):
    def change(arrays, header):
        if metadata == "drop":
            del header["metadata"]
        else:
            header["metadata"] = metadata

    path = _rewrite(_recording().save(tmp_path / "r.npz"), change)
    with pytest.raises(FileFormatError) as info:
        BimanualRecording.load(path)
    assert "metadata" in info.value.problem and str(path) in str(info.value), str(info.value)


@pytest.mark.parametrize("value", [np.array(["0.1", "0.2", "0.3"]), np.array([True, False, True])])
def test_arrays_that_are_not_real_numbers_are_refused(tmp_path, value):
    path = _rewrite(_recording().save(tmp_path / "r.npz"), lambda arrays, header: arrays.update(object_position=value))
    with pytest.raises(FileFormatError, match="object_position.*real numbers"):
        BimanualRecording.load(path)
