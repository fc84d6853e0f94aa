"""``PointCloud.rgb``: float32 in [0, 1] on every read, whether it was given as float or as 8-bit colours."""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest

from graphwrit3r.model.io import PointCloud
from graphwrit3r.model.io.types import unit_colours

BYTES = np.array([[0, 128, 255], [51, 102, 204]], np.uint8)


def _cloud(rgb: np.ndarray) -> PointCloud:
    return PointCloud(xyz=np.zeros((len(rgb), 3), np.float32), rgb=rgb)


def test_uint8_colours_are_kept_until_read_then_float():
    cloud = _cloud(BYTES)
    assert cloud.rgb_as_stored.dtype == np.uint8
    rgb = cloud.rgb
    assert rgb.dtype == np.float32 and rgb.shape == (2, 3)
    np.testing.assert_allclose(rgb, BYTES / 255.0, rtol=1e-6)
    assert rgb[0, 0] == 0.0 and rgb[0, 2] == 1.0
    assert cloud.rgb_as_stored is rgb  # converted once, then held as float
    assert cloud.rgb is rgb


def test_unit_colours_match_the_division():
    every = np.arange(256, dtype=np.uint8).reshape(-1, 1)
    np.testing.assert_array_equal(unit_colours(every), (every.astype(np.float32) * np.float32(1 / 255)))
    assert unit_colours(every).max() == 1.0


def test_float_colours_are_returned_as_given():
    rgb = np.full((2, 3), 0.25, np.float32)
    cloud = _cloud(rgb)
    assert cloud.rgb is rgb and cloud.rgb_as_stored is rgb


def test_edits_after_reading_stay():
    cloud = _cloud(BYTES.copy())
    cloud.rgb[1] = 0.5
    assert np.all(cloud.rgb[1] == 0.5) and cloud.rgb[0, 2] == 1.0


def test_assigning_uint8_later_converts_on_the_next_read():
    cloud = _cloud(np.zeros((2, 3), np.float32))
    cloud.rgb = BYTES
    assert cloud.rgb_as_stored.dtype == np.uint8 and cloud.rgb[1, 2] == np.float32(204) * np.float32(1 / 255)


def test_rgb_is_still_a_required_field():
    with pytest.raises(TypeError, match="rgb"):
        PointCloud(xyz=np.zeros((1, 3), np.float32))  # type: ignore[call-arg]
    assert [f.name for f in dataclasses.fields(PointCloud)][:2] == ["xyz", "rgb"]


def test_replace_pickle_and_equality_see_float_colours():
    cloud = _cloud(BYTES)
    moved = dataclasses.replace(cloud, xyz=cloud.xyz + 1)
    assert moved.rgb.dtype == np.float32
    np.testing.assert_array_equal(moved.rgb, _cloud(BYTES).rgb)
    back = pickle.loads(pickle.dumps(_cloud(BYTES)))
    assert back.rgb_as_stored.dtype == np.uint8
    np.testing.assert_array_equal(back.rgb, cloud.rgb)
    assert "rgb=array" in repr(_cloud(BYTES))
