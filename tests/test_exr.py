"""EXR frames (mitsuba_scenes.exr): bit-exact round trip, layouts and channel types, half floats, far depth, the
standard attributes, size estimates, no-overwrite writes, contiguity (the atomic writer itself: test_files.py;
Cryptomatte: test_cryptomatte.py)."""

from __future__ import annotations

import numpy as np
import OpenEXR
import pytest

from fractions import Fraction

from mitsuba_scenes.exr import (COMPRESSIONS, LAYOUTS, camera_attributes, expected_frame_bytes, frames_per_second,
                                read_exr, world_to_camera, world_to_ndc, write_exr)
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


def _types(path):
    with OpenEXR.File(str(path), separate_channels=True) as f:
        return f.header()["compression"], {name: c.pixels.dtype for name, c in f.channels().items()}


F16, F32, U32 = np.dtype(np.float16), np.dtype(np.float32), np.dtype(np.uint32)
CRYPTO = {f"CryptoObject00.{c}": F32 for c in "RGBA"}


def _all_channels(h=12, w=17):
    ids = np.arange(h * w).reshape(h, w) % 3
    return dict(alpha=(ids > 0).astype(np.float32), depth=np.ones((h, w)), segment_id=ids,
                cryptomatte=(ids, ["a", "b"]))


def test_default_file_is_zip_with_standard_layer_names(tmp_path):
    compression, types = _types(write_exr(tmp_path / "f.exr", _rgb(), **_all_channels()))
    assert compression == OpenEXR.ZIP_COMPRESSION
    assert types == {"R": F32, "G": F32, "B": F32, "A": F32, "depth.Z": F32, "IndexOB.X": U32, **CRYPTO}


def test_half_halves_only_the_colour(tmp_path):
    rgb = _rgb()
    rgb[0, 0] = rgb[1, 1] = 0.5  # _rgb's extremes overflow or underflow half floats
    p = write_exr(tmp_path / "f.exr", rgb, half=True, **_all_channels())
    _, types = _types(p)
    assert types == {"R": F16, "G": F16, "B": F16, "A": F16, "depth.Z": F32, "IndexOB.X": U32, **CRYPTO}
    im = read_exr(p)
    assert im.rgb.dtype == np.float32 and np.array_equal(im.rgb, rgb.astype(np.float16).astype(np.float32))
    assert np.array_equal(im.alpha, _all_channels()["alpha"])  # 0 and 1 are exact in half


def test_blender_layout_uses_blenders_own_names(tmp_path):
    _, types = _types(write_exr(tmp_path / "f.exr", _rgb(), layout="blender", **_all_channels()))
    assert types == {**{f"ViewLayer.Combined.{c}": F32 for c in "RGBA"}, "ViewLayer.Depth.Z": F32,
                     "ViewLayer.IndexOB.X": U32, **{f"ViewLayer.CryptoObject00.{c}": F32 for c in "RGBA"}}
    assert LAYOUTS["blender"]["cryptomatte"] == "ViewLayer.CryptoObject"


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
def test_every_layout_reads_back(tmp_path, layout):
    rgb, extra = _rgb(), _all_channels()
    im = read_exr(write_exr(tmp_path / "f.exr", rgb, layout=layout, **extra))
    assert im.rgb.tobytes() == rgb.tobytes() and np.array_equal(im.alpha, extra["alpha"])
    assert np.array_equal(im.depth, extra["depth"]) and np.array_equal(im.segment_id, extra["segment_id"])
    np.testing.assert_array_equal(im.cryptomatte.matte("b"), (extra["segment_id"] == 2).astype(np.float32))


def test_rgba_array_is_colour_plus_alpha(tmp_path):
    rgba = np.random.default_rng(3).random((6, 7, 4)).astype(np.float32)
    im = read_exr(write_exr(tmp_path / "f.exr", rgba))
    assert im.rgb.tobytes() == np.ascontiguousarray(rgba[..., :3]).tobytes()
    assert im.alpha.tobytes() == np.ascontiguousarray(rgba[..., 3]).tobytes()


def test_files_of_the_earlier_layout_still_read(tmp_path):
    p = tmp_path / "old.exr"
    rgb, z, ids = _rgb(), np.full((12, 17), 2.5, np.float32), np.full((12, 17), 7, np.uint32)
    OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION}, {"RGB": rgb, "Z": z, "segment_id": ids}).write(str(p))
    im = read_exr(p)
    assert im.rgb.tobytes() == rgb.tobytes() and np.array_equal(im.depth, z) and np.array_equal(im.segment_id, ids)
    assert im.alpha is None and im.cryptomatte is None


def test_far_depth_replaces_only_the_infinite_depth(tmp_path):
    depth = np.array([[1.5, np.inf], [np.inf, 1e3]])
    assert np.array_equal(read_exr(write_exr(tmp_path / "a.exr", np.zeros((2, 2, 3)), depth=depth)).depth,
                          depth.astype(np.float32))  # default: inf kept
    im = read_exr(write_exr(tmp_path / "b.exr", np.zeros((2, 2, 3)), depth=depth, far_depth=1e10))
    np.testing.assert_array_equal(im.depth, np.array([[1.5, 1e10], [1e10, 1e3]], np.float32))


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
    for name, fn in (("worldToCamera", world_to_camera), ("worldToNDC", world_to_ndc)):  # M44f
        assert a[name].dtype == np.float32 and a[name].shape == (4, 4)
        np.testing.assert_array_equal(a[name], fn(cam))


def test_standard_attributes_round_trip_with_their_exr_types(tmp_path):
    attrs = {"framesPerSecond": Fraction(30000, 1001), "owner": "Jane Doe", "comments": "walker: frame 3",
             "worldToCamera": np.eye(4, dtype=np.float32)}
    a = read_exr(write_exr(tmp_path / "f.exr", _rgb(), attributes=attrs)).attributes
    assert a["framesPerSecond"] == Fraction(30000, 1001) and isinstance(a["framesPerSecond"], Fraction)
    assert a["owner"] == "Jane Doe" and a["comments"] == "walker: frame 3"


CAM = Camera([3.0, -4.0, 1.5], [0.25, 0.0, 0.875], [0, 0, 1], 40.0, 160, 120)


def test_world_to_camera_is_openexrs_camera_space():
    """Row vectors (p @ M); origin at the eye; +x image right, +y image up, +z forward (depth)."""
    M = world_to_camera(CAM).astype(np.float64)
    np.testing.assert_allclose(np.r_[CAM.eye, 1.0] @ M, [0, 0, 0, 1], atol=1e-6)
    f, r, v = CAM.basis()
    np.testing.assert_allclose(np.r_[CAM.eye + 2 * f, 1] @ M, [0, 0, 2, 1], atol=1e-6)
    np.testing.assert_allclose(np.r_[CAM.eye + r, 1] @ M, [1, 0, 0, 1], atol=1e-6)
    np.testing.assert_allclose(np.r_[CAM.eye + v, 1] @ M, [0, 1, 0, 1], atol=1e-6)
    assert np.linalg.det(M[:3, :3]) < 0  # left-handed, as the OpenEXR documentation says


def test_world_to_ndc_maps_points_to_their_pixels():
    pts = np.array([[0.3, 0.1, 0.9], [0.0, 0.2, 1.5], [0.6, -0.4, 0.2], CAM.target])
    xy, _ = CAM.project(pts)
    q = np.c_[pts, np.ones(len(pts))] @ world_to_ndc(CAM).astype(np.float64)
    ndc = q[:, :2] / q[:, 3:]
    np.testing.assert_allclose(ndc * [CAM.width, CAM.height], xy, atol=1e-3)  # pixels
    np.testing.assert_allclose(ndc[3], [0.5, 0.5], atol=1e-6)  # the target is the image centre
    corner = CAM.eye + CAM.pixel_directions(0, 0)  # pixel (0, 0) is the top left: NDC just inside (0, 0)
    q = np.r_[corner, 1] @ world_to_ndc(CAM).astype(np.float64)
    np.testing.assert_allclose(q[:2] / q[3], [0.5 / CAM.width, 0.5 / CAM.height], atol=1e-6)
    assert np.linalg.matrix_rank(world_to_ndc(CAM).astype(np.float64)) == 4


@pytest.mark.parametrize("times, fps, want", [
    (np.arange(10) / 25.0, None, Fraction(25)),
    (np.arange(10) * 1001 / 30000, None, Fraction(30000, 1001)),
    (np.arange(10) / 44.0, 24000 / 1001, Fraction(24000, 1001)),  # the motion's own rate wins
    ([0.0], None, None),
    ([0.0], 50, Fraction(50)),
])
def test_frames_per_second(times, fps, want):
    assert frames_per_second(times, fps) == want


def test_frames_per_second_of_an_odd_rate_is_close():
    got = frames_per_second(np.arange(5) * 0.02273842, None)
    assert got.denominator <= 1001 and abs(float(got) - 1 / 0.02273842) < 1e-5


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
    ({"rgb": np.zeros((4, 5, 5))}, r"rgb must have shape \(H, W, 3\) or \(H, W, 4\)"),
    ({"rgb": np.zeros((4, 5, 4)), "alpha": np.ones((4, 5))}, "alpha must be None when rgb has 4"),
    ({"alpha": np.ones((4, 6))}, r"alpha must have the image size \(4, 5\)"),
    ({"half": 1}, "half must be True or False"),
    ({"far_depth": 0.0}, r"far_depth must be in \(0, "),
    ({"far_depth": np.inf}, r"far_depth must be in \(0, "),
    ({"far_depth": True}, "far_depth must be None or a number"),
    ({"layout": "nuke"}, "layout must be one of 'standard', 'blender'"),
    ({"cryptomatte": np.zeros((4, 5), int)}, r"cryptomatte must be a tuple \(ids, names\)"),
    ({"cryptomatte": (np.full((4, 5), 2), ["a"])}, r"ids must be in \[0, 1\]"),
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


@pytest.mark.parametrize("half", [False, True])
def test_uncompressed_size_estimate_is_exact_but_for_the_header(tmp_path, half):
    h, w = 30, 40
    p = write_exr(tmp_path / "f.exr", np.ones((h, w, 3)), compression="none", half=half, **_all_channels(h, w))
    want = expected_frame_bytes(w, h, half=half, depth=True, segment_ids=True, cryptomatte=True,
                                compression="none")
    assert 0 <= want - p.stat().st_size <= 2000  # the estimate allows for render_sequence's ~2 KB header


def test_size_estimates():
    big = expected_frame_bytes(640, 480)
    assert 2.1e6 < big < 2.5e6  # measured: 2.30 MB for a ZIP RGBA frame of the "45" view
    assert 0.14e6 < expected_frame_bytes(640, 480, half=True) < 0.18e6  # measured 0.16 MB
    assert expected_frame_bytes(640, 480, coverage=0.5) < big < expected_frame_bytes(640, 480, depth=True)
    for c in COMPRESSIONS:
        sizes = [expected_frame_bytes(64, 48, compression=c, **dict.fromkeys(k, True))
                 for k in ((), ("depth",), ("depth", "segment_ids"), ("depth", "segment_ids", "cryptomatte"))]
        assert sizes == sorted(sizes) and expected_frame_bytes(64, 48, compression=c, half=True) <= sizes[0]
    with pytest.raises(ValueError, match="compression must be one of"):
        expected_frame_bytes(64, 48, compression="jpeg")
    with pytest.raises(ValueError, match=r"coverage must be in \[0, 1\]"):
        expected_frame_bytes(64, 48, coverage=2)


# --- hostile files: read_exr raises what it documents (fuzzed in test_hostile_files.py) --------------------------
def test_read_refuses_what_is_not_an_exr_file(tmp_path):
    (tmp_path / "empty.exr").write_bytes(b"")
    with pytest.raises(ValueError, match=r"empty.exr' is not an EXR file \(it is empty\)"):
        read_exr(tmp_path / "empty.exr")
    (tmp_path / "text.exr").write_text("not an image")
    with pytest.raises(ValueError, match="text.exr' is not an EXR file .*OpenEXR magic number"):
        read_exr(tmp_path / "text.exr")
    with pytest.raises(IsADirectoryError, match="is a folder"):
        read_exr(tmp_path)
    with pytest.raises(FileNotFoundError, match="no EXR file"):
        read_exr(tmp_path / "text.exr" / "below.exr")


@pytest.mark.parametrize("keep", [lambda n: 8, lambda n: 100, lambda n: n // 2, lambda n: n - 10],
                         ids=["magic-and-version", "in-the-header", "half", "all-but-10-bytes"])
def test_read_truncated_file_is_a_value_error_naming_it(tmp_path, keep):
    data = write_exr(tmp_path / "f.exr", _rgb(), depth=np.ones((12, 17))).read_bytes()
    (tmp_path / "cut.exr").write_bytes(data[:keep(len(data))])
    with pytest.raises(ValueError, match="cut.exr' is not a readable EXR file"):  # OpenEXR: RuntimeError or
        read_exr(tmp_path / "cut.exr")                                           # ValueError "0 parts"


def test_read_refuses_a_huge_data_window_before_decoding(tmp_path):
    import struct

    data = bytearray(write_exr(tmp_path / "f.exr", _rgb()).read_bytes())
    i = data.index(b"dataWindow\0box2i\0") + len(b"dataWindow\0box2i\0") + 4  # after the attribute's size
    data[i:i + 16] = struct.pack("<4i", 0, 0, 32767, 32767)
    (tmp_path / "big.exr").write_bytes(bytes(data))
    with pytest.raises(ValueError, match=r"declares a data window of 32768 x 32768 pixels, 12884901888 bytes"):
        read_exr(tmp_path / "big.exr")


def test_read_refuses_a_corrupt_cryptomatte_manifest(tmp_path):
    ids = np.arange(12 * 17).reshape(12, 17) % 3
    p = write_exr(tmp_path / "f.exr", _rgb(), cryptomatte=(ids, ["a", "b"]))
    with OpenEXR.File(str(p), separate_channels=True) as f:
        header, channels = dict(f.header()), {k: c.pixels.copy() for k, c in f.channels().items()}
    key = next(k for k in header if k.endswith("/manifest"))
    for bad in ("{not json", '{"a": "xyz"}', '["a"]', '{"a": "1ffffffff"}'):
        header[key] = bad
        OpenEXR.File(header, channels).write(str(tmp_path / "bad.exr"))
        with pytest.raises(ValueError, match="bad.exr' has a corrupt Cryptomatte layer"):
            read_exr(tmp_path / "bad.exr")


def test_read_refuses_channels_of_the_wrong_type(tmp_path):
    rgb = _rgb()
    for name, arr, want in (("depth.Z", np.ones((12, 17), np.uint32), "expected float"),
                            ("IndexOB.X", np.ones((12, 17), np.float32), "expected uint32")):
        OpenEXR.File({}, {"RGB": rgb, name: arr}).write(str(tmp_path / "t.exr"))
        with pytest.raises(ValueError, match=f"has channel '{name}' of type .*{want}"):
            read_exr(tmp_path / "t.exr")


_RGB = np.zeros((2, 3, 3), np.float32)


@pytest.mark.parametrize("kwargs, name", [
    *[({"attributes": {"foo": v}}, r"attributes\['foo'\] must be") for v in
      (object(), None, {"a": 1}, np.zeros((5, 5)), 2**40, -2**31 - 1, True, Fraction(2**40, 3), Fraction(1, 2**33),
       ("a", 1), [], (), 1j, b"abc", np.zeros(3, np.complex128), np.zeros((2, 2)), np.zeros(4, np.int32),
       np.zeros(3, np.int64) + 2**40, np.array(["a", "b", "c"]))],
    ({"attributes": {"": 1}}, "attributes keys must be non-empty str"),
    ({"attributes": {1: 2}}, "attributes keys must be non-empty str"),
    ({"attributes": "notadict"}, "attributes must be a mapping"),
    ({"attributes": {"channels": 1}}, "attributes must not set the structural"),
    ({"rgb": _RGB + 1j}, "rgb must be real"),
    ({"rgb": np.full((2, 3, 3), "x")}, "rgb must hold numbers"),
    ({"depth": np.full((2, 3), "1.0x")}, "depth must hold numbers"),
    ({"depth": np.zeros((2, 3)) + 1j}, "depth must be real"),
    ({"cryptomatte": (np.zeros((2, 3), int), "head")}, "cryptomatte names must be a sequence"),
    ({"cryptomatte": (np.zeros((2, 3), int), None)}, "cryptomatte names must be a sequence"),
    ({"cryptomatte": (np.zeros((2, 3), int), ["a", 5])}, "cryptomatte names must be a sequence"),
    ({"far_depth": 1e10}, "far_depth sets the background of depth: pass depth too"),
], ids=repr)
def test_hostile_inputs_are_refused_naming_the_parameter(tmp_path, kwargs, name):
    """Hostile inputs: a ValueError naming the parameter (or attribute key), before anything is written."""
    kwargs = dict(kwargs)
    rgb = kwargs.pop("rgb", _RGB)
    target = tmp_path / "a.exr"
    with pytest.raises(ValueError, match=name):
        write_exr(target, rgb, **kwargs)
    assert not target.exists() and not list(tmp_path.iterdir())


@pytest.mark.parametrize("value, back", [
    (5, 5), (-2**31, -2**31), (np.int64(7), 7), (1.5, 1.5), (np.float32(0.5), 0.5), ("héllo", "héllo"),
    (Fraction(30000, 1001), Fraction(30000, 1001)), (("a", "b"), ["a", "b"]), (["a"], ["a"]),
    (np.arange(3.0), np.arange(3.0)), ((1.0, 2.0), [1.0, 2.0]), (np.eye(4, dtype=np.float32), np.eye(4)),
    (np.eye(3), np.eye(3)), ((1, 2, 3), [1, 2, 3]), (np.arange(6, dtype=np.float32), np.arange(6.0)),
    (np.array([2.5]), [2.5]),
], ids=repr)
def test_accepted_attributes_read_back(tmp_path, value, back):
    """Every attribute type check_attributes lets through is written and read back faithfully."""
    path = write_exr(tmp_path / "a.exr", _RGB, attributes={"foo": value})
    got = read_exr(path).attributes["foo"]
    if isinstance(back, (int, float, str, Fraction)):
        assert got == back and type(got) is type(back)
    else:
        np.testing.assert_array_equal(np.asarray(got), np.asarray(back))
