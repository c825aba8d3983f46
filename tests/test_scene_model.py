"""The Scene record: serialisable, hashable by content, validated."""

import pickle

import pytest

from rockcat.scene import Scene, hash_files


def test_scene_roundtrips_through_json_and_pickle(tmp_path):
    f = tmp_path / "a.img"
    f.write_bytes(b"abc")
    s = Scene("MER2:X", "rover", "mer", str(tmp_path), ("a.img",), hash_files([f]), {"sol": 3, "camera": {"c": [0, 0, 1]}})
    assert Scene.from_json(s.to_json()) == s
    assert Scene.from_json(s.to_json()).meta == s.meta
    assert pickle.loads(pickle.dumps(s)) == s


def test_content_hash_follows_bytes_not_time(tmp_path):
    f = tmp_path / "a.img"
    f.write_bytes(b"abc")
    h1 = hash_files([f])
    f.write_bytes(b"abc")
    assert hash_files([f]) == h1
    f.write_bytes(b"abd")
    assert hash_files([f]) != h1


def test_unknown_kind_is_refused():
    with pytest.raises(ValueError, match="kind"):
        Scene("x", "lidar", "mer", "/", ("a",), "")
