"""EXR frames (mitsuba_scenes.exr): bit-exact round trip, attributes, no-overwrite writes, contiguity (the atomic
writer itself: test_files.py)."""

from __future__ import annotations

import numpy as np
import OpenEXR
import pytest

from mitsuba_scenes.exr import COMPRESSIONS, camera_attributes, read_exr, write_exr
from mitsuba_scenes.cameras import Camera


def _rgb(h=12, w=17, seed=0):
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((h, w, 3)).astype(np.float32) * 10
    a[0, 0] = [np.float32(1e-38), np.float32(3.4e38), np.float32(-0.0)]  # subnormal-ish, huge, signed zero
    a[1, 1] = [np.inf, 0.1, np.nextafter(np.float32(1), np.float32(2))]
    return a


def _files(folder):
    return sorted(p.name for p in folder.iterdir())


@pytest.mark.parametrize("compression", COMPRESSIONS)
def test_round_trip_is_bit_exact(tmp_path, compression):
    rgb = _rgb()
    depth = np.abs(_rgb(seed=1)[..., 0])
    depth[2, 3] = np.inf
    ids = np.random.default_rng(2).integers(0, 2**32, size=rgb.shape[:2], dtype=np.uint64).astype(np.uint32)
    ids[0, 0] = 2**32 - 1
    p = write_exr(tmp_path / "f.exr", rgb, depth=depth, segment_id=ids, compression=compression)
    im = read_exr(p)
    assert im.rgb.dtype == np.float32 and im.depth.dtype == np.float32 and im.segment_id.dtype == np.uint32
    assert im.rgb.tobytes() == rgb.tobytes()
    assert im.depth.tobytes() == depth.tobytes()
    assert np.array_equal(im.segment_id, ids)


def test_default_file_is_zip_with_rgb_float_channels(tmp_path):
    p = write_exr(tmp_path / "f.exr", _rgb(), depth=np.ones((12, 17)), segment_id=np.zeros((12, 17), int))
    with OpenEXR.File(str(p), separate_channels=True) as f:
        compression = f.header()["compression"]
        types = {name: c.pixels.dtype for name, c in f.channels().items()}
    assert compression == OpenEXR.ZIP_COMPRESSION
    f32 = np.dtype(np.float32)
    assert types == {"R": f32, "G": f32, "B": f32, "Z": f32, "segment_id": np.dtype(np.uint32)}


def test_rgb_only_file_has_no_optional_channels(tmp_path):
    im = read_exr(write_exr(tmp_path / "f.exr", _rgb()))
    assert im.depth is None and im.segment_id is None


def test_attributes_round_trip(tmp_path):
    cam = Camera([3.0, -4.0, 1.5], [0.25, 0.0, 0.875], [0, 0, 1], 40.0, 17, 12)
    attrs = {"frame": 12, "time_s": 0.48, "view": "45", "walker_version": "0.1.0", **camera_attributes(cam)}
    im = read_exr(write_exr(tmp_path / "f.exr", _rgb(), attributes=attrs))
    a = im.attributes
    assert a["frame"] == 12 and a["view"] == "45" and a["walker_version"] == "0.1.0"
    assert a["time_s"] == float(np.float32(0.48))  # EXR scalar float attributes are 32-bit
    np.testing.assert_array_equal(a["camera_eye"], cam.eye)  # float64 vectors are exact
    np.testing.assert_array_equal(a["camera_target"], cam.target)
    np.testing.assert_array_equal(a["camera_up"], cam.up)
    np.testing.assert_array_equal(a["camera_fov_deg"], [40.0])


@pytest.mark.parametrize("make", [
    lambda a: a.transpose(1, 0, 2),                     # transposed view
    lambda a: a[::2, ::3],                              # strided slice
    lambda a: np.asfortranarray(a),                     # Fortran order
    lambda a: a[..., ::-1],                             # reversed channels (negative stride)
], ids=["transposed", "strided", "fortran", "reversed"])
def test_non_contiguous_input_is_written_correctly(tmp_path, make):
    view = make(_rgb(20, 30))
    assert not view.flags.c_contiguous
    depth = make(np.abs(_rgb(20, 30, seed=3)))[..., 0]
    im = read_exr(write_exr(tmp_path / "f.exr", view, depth=depth))
    assert np.array_equal(im.rgb, view, equal_nan=True)
    assert np.array_equal(im.depth, depth)


def test_float64_input_is_stored_as_float32(tmp_path):
    rgb = np.random.default_rng(4).random((5, 6, 3))
    im = read_exr(write_exr(tmp_path / "f.exr", rgb))
    assert np.array_equal(im.rgb, rgb.astype(np.float32))


def test_existing_file_is_not_overwritten(tmp_path):
    p = write_exr(tmp_path / "f.exr", _rgb(seed=5))
    before = p.read_bytes()
    with pytest.raises(FileExistsError, match="overwrite"):
        write_exr(p, _rgb(seed=6))
    assert p.read_bytes() == before
    assert _files(tmp_path) == ["f.exr"]  # no temporary file left behind


def test_overwrite_replaces(tmp_path):
    p = write_exr(tmp_path / "f.exr", _rgb(seed=5))
    write_exr(p, _rgb(seed=6), overwrite=True)
    assert np.array_equal(read_exr(p).rgb, _rgb(seed=6))
    assert _files(tmp_path) == ["f.exr"]


def test_missing_folder(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        write_exr(tmp_path / "nope" / "f.exr", _rgb())


@pytest.mark.parametrize("kwargs, match", [
    ({"rgb": np.zeros((4, 5))}, r"rgb must have shape \(H, W, 3\)"),
    ({"rgb": np.zeros((4, 5, 4))}, r"rgb must have shape \(H, W, 3\)"),
    ({"rgb": np.zeros((0, 5, 3))}, "rgb must not be empty"),
    ({"depth": np.zeros((4, 6))}, r"depth must have the image size \(4, 5\)"),
    ({"segment_id": np.full((4, 5), -1)}, r"segment_id must be in \[0, 2\*\*32 - 1\]"),
    ({"segment_id": np.zeros((4, 5), np.float32)}, "segment_id must hold integers"),
    ({"attributes": {"compression": 1}}, "structural EXR attribute 'compression'"),
    ({"compression": "dwaa"}, "compression must be one of 'zip'"),
])
def test_bad_input_names_the_parameter(tmp_path, kwargs, match):
    args = {"rgb": np.zeros((4, 5, 3)), **kwargs}
    rgb = args.pop("rgb")
    with pytest.raises(ValueError, match=match):
        write_exr(tmp_path / "f.exr", rgb, **args)
    assert _files(tmp_path) == []


def test_read_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="no EXR file"):
        read_exr(tmp_path / "missing.exr")


def test_read_file_without_rgb(tmp_path):
    p = tmp_path / "z.exr"
    OpenEXR.File({}, {"Z": np.zeros((3, 3), np.float32)}).write(str(p))
    with pytest.raises(ValueError, match="has no R, G, B channel"):
        read_exr(p)
