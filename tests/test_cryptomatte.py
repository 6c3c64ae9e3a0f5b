"""Cryptomatte (mitsuba_scenes.cryptomatte): the hash against published values, the float conversion, and
rendered frames decoded with the Psyop specification's own algorithm (1.2.0), written out here from the
specification rather than taken from the module under test."""

from __future__ import annotations

import json
import re
import struct

import numpy as np
import OpenEXR
import pytest

import walker
from mitsuba_scenes import cryptomatte as cm
from mitsuba_scenes import reference
from mitsuba_scenes.exr import read_exr, write_exr
from mitsuba_scenes.render import render_sequence
from mitsuba_scenes.scene import describe

W, H = 64, 48

# MurmurHash3_x86_32: the values smhasher's reference implementation gives (the usual published test
# vectors), and the specification's own examples ("torus", "равнина"; unsigned).
HASHES = [
    (b"", 0, 0x00000000), (b"", 1, 0x514E28B7), (b"", 0xFFFFFFFF, 0x81F16F39),
    (b"\x00\x00\x00\x00", 0, 0x2362F9DE), (b"\xff\xff\xff\xff", 0, 0x76293B50),
    (b"Hello, world!", 0, 0xC0363E43), (b"Hello, world!", 1234, 0xFAF6CDB3),
    (b"The quick brown fox jumps over the lazy dog", 0, 0x2E4FF723),
    ("torus".encode(), 0, 4053562365), ("равнина".encode(), 0, 2518896926),
]

# Float IDs from the Psyop Nuke plug-in's tests (cryptomatte_utilities_tests.py) and the specification.
FLOAT_IDS = {"hello": 6.0705627102400005616e-17, "cube": -4.08461912519e+15, "sphere": 2.79018604383e+15,
             "plane": 3.66557617593e-11, "равнина": -1.3192631212399999468e-25,
             "mädchen": 6.2361298211599995797e+25, "torus": -1.54943624832e+30}


@pytest.mark.parametrize("data, seed, want", HASHES, ids=lambda v: repr(v)[:20])
def test_murmurhash3_matches_published_values(data, seed, want):
    assert cm.murmurhash3_32(data, seed) == want


def test_murmurhash3_hashes_str_as_utf8():
    assert cm.murmurhash3_32("равнина") == cm.murmurhash3_32("равнина".encode("utf-8")) == 2518896926


@pytest.mark.parametrize("name, value", FLOAT_IDS.items())
def test_float_ids_match_the_specification(name, value):
    assert cm.name_id(name) == np.float32(value)


def _spec_float(h: int) -> float:
    """The specification's Python example (mm3hash_float), on an unsigned hash."""
    exp = h >> 23 & 255
    if exp in (0, 255):
        h ^= 1 << 23
    return struct.unpack("<f", struct.pack("<L", h & 0xFFFFFFFF))[0]


@pytest.mark.parametrize("h", [0, 1, 0x007FFFFF, 0x80000000, 0x807FFFFF, 0x7F800000, 0x7FC00000, 0xFFFFFFFF,
                               0x3F800000, 0xC0363E43])
def test_exponent_fix_keeps_ids_normal_finite_numbers(h):
    f = cm.hash_to_float32(h)
    assert np.isfinite(f) and f != 0 and abs(f) >= np.finfo(np.float32).tiny
    assert float(f) == _spec_float(h)
    bits = int(np.array([f], np.float32).view(np.uint32)[0])
    exponent = (h >> 23) & 0xFF
    assert bits == (h ^ (1 << 23) if exponent in (0, 255) else h)


def test_names_whose_hash_needs_the_exponent_fix():
    found = [n for n in (f"seg{k}" for k in range(3000)) if (cm.murmurhash3_32(n) >> 23) & 0xFF in (0, 255)]
    assert found  # about 1 in 128
    for n in found:
        f = cm.name_id(n)
        assert np.isfinite(f) and abs(f) >= np.finfo(np.float32).tiny and float(f) == _spec_float(cm.murmurhash3_32(n))


def test_manifest_holds_the_bits_of_the_float_id_not_the_raw_hash():
    name = next(n for n in (f"seg{k}" for k in range(3000)) if (cm.murmurhash3_32(n) >> 23) & 0xFF in (0, 255))
    _, attrs = cm.encode(np.array([[1]]), [name])
    manifest = json.loads(attrs[f"cryptomatte/{cm.layer_key('CryptoObject')}/manifest"])
    assert manifest[name] == f"{cm.murmurhash3_32(name) ^ (1 << 23):08x}"


def test_layer_key_is_7_hex_digits_of_the_type_names_id():
    assert cm.layer_key("CryptoObject") == cm.id_hex(cm.name_id("CryptoObject"))[:7]
    assert re.fullmatch(r"[0-9a-f]{7}", cm.layer_key("CryptoObject"))
    assert cm.id_hex(np.float32(1.0)) == "3f800000"


def test_encode_one_object_per_pixel():
    ids = np.array([[0, 1, 2], [2, 2, 0]])
    channels, attrs = cm.encode(ids, ["a", "b"])
    layer = channels["CryptoObject00"]
    assert layer.dtype == np.float32 and layer.shape == (2, 3, 4)
    np.testing.assert_array_equal(layer[..., 0], np.array([0, cm.name_id("a"), cm.name_id("b")], np.float32)[ids])
    np.testing.assert_array_equal(layer[..., 1], (ids > 0).astype(np.float32))
    assert not layer[..., 2:].any()  # rank 1: nothing
    key = cm.layer_key("CryptoObject")
    assert attrs[f"cryptomatte/{key}/name"] == "CryptoObject"
    assert attrs[f"cryptomatte/{key}/hash"] == "MurmurHash3_32"
    assert attrs[f"cryptomatte/{key}/conversion"] == "uint32_to_float32"
    assert json.loads(attrs[f"cryptomatte/{key}/manifest"]) == {"a": cm.id_hex(cm.name_id("a")),
                                                               "b": cm.id_hex(cm.name_id("b"))}


@pytest.mark.parametrize("ids, names, type_name, match", [
    ([[0, 3]], ["a", "b"], "CryptoObject", r"ids must be in \[0, 2\]"),
    ([[0, -1]], ["a"], "CryptoObject", r"ids must be in \[0, 1\]"),
    ([[0.5]], ["a"], "CryptoObject", "ids must be an"),
    ([[0]], ["a", "a"], "CryptoObject", "names must be distinct"),
    ([[0]], ["a"], "Crypto Object", "type_name must be a layer name"),
])
def test_encode_refuses_bad_input(ids, names, type_name, match):
    with pytest.raises(ValueError, match=match):
        cm.encode(np.array(ids), names, type_name=type_name)


# ---- decoding rendered frames with the specification's algorithm ------------------------------------------

def _spec_decode(path):
    """Per the specification: find ``cryptomatte/<key>/name``, check hash and conversion, gather the
    ``{name}NN`` layers' ranks (R, G = ID, coverage of rank 2 NN; B, A = rank 2 NN + 1), unpack the manifest's
    hex strings to float32 IDs. Returns (type name, key, manifest {name: float32}, ids (H, W, R), coverage,
    channel types)."""
    with OpenEXR.File(str(path), separate_channels=True) as f:
        chans = {n: np.array(c.pixels) for n, c in f.channels().items()}
        header = dict(f.header())
    keys = {m.group(1): v for k, v in header.items() if (m := re.fullmatch(r"cryptomatte/(\w{1,7})/name", k))}
    assert len(keys) == 1, keys
    key, name = next(iter(keys.items()))
    assert header[f"cryptomatte/{key}/hash"] == "MurmurHash3_32"
    assert header[f"cryptomatte/{key}/conversion"] == "uint32_to_float32"
    manifest = {n: np.float32(struct.unpack("<f", bytes.fromhex(h)[::-1])[0])
                for n, h in json.loads(header[f"cryptomatte/{key}/manifest"]).items()}
    layers = sorted({c.rsplit(".", 1)[0] for c in chans if re.fullmatch(re.escape(name) + r"\d\d\.[RGBA]", c)})
    assert layers and layers[0] == name + "00"
    ids = np.stack([chans[f"{lay}.{c}"] for lay in layers for c in "RB"], axis=-1)
    cov = np.stack([chans[f"{lay}.{c}"] for lay in layers for c in "GA"], axis=-1)
    types = {c: chans[c].dtype for c in chans if c.startswith(name)}
    return name, key, manifest, ids, cov, types


@pytest.fixture(scope="module")
def motion():
    return walker.walk(walker.HumanModel(), 1.3, 1, samples_per_step=25)


@pytest.mark.render
@pytest.mark.parametrize("view, floor, layout, half", [("side", False, "standard", False),
                                                     ("45", True, "blender", True)])
def test_rendered_cryptomatte_decodes_to_the_right_segment(motion, tmp_path, view, floor, layout, half):
    files = render_sequence(motion, tmp_path, view, W, H, frames=[2], workers=1, cryptomatte=True, floor=floor,
                            layout=layout, half=half, preview=False, progress=False)
    name, key, manifest, ids, cov, types = _spec_decode(files[0])
    assert name == ("CryptoObject" if layout == "standard" else "ViewLayer.CryptoObject")
    assert key == cm.layer_key(name)
    assert set(types.values()) == {np.dtype(np.float32)}  # also with half=True
    want_names = [*walker.SEGMENTS, *(["floor"] if floor else [])]
    assert sorted(manifest) == sorted(want_names)
    lookup = {float(v): n for n, v in manifest.items()}
    fs = describe(motion, 2, view, W, H, floor=floor)
    # known pixels: the projected centre of each segment whose centre ray hits that segment
    xy, _ = fs.camera.project(fs.centers)
    _, ref_ids = reference.hits(fs)
    checked = 0
    for k, seg in enumerate(fs.names):
        i, j = int(xy[k, 0]), int(xy[k, 1])
        if 0 <= i < W and 0 <= j < H and ref_ids[j, i] == k:
            assert lookup[float(ids[j, i, 0])] == seg and cov[j, i, 0] == 1.0
            checked += 1
    assert checked >= 12  # 14 of 16 in "side", 15 in "45"
    # every pixel: rank 0 is the object the pixel-centre ray hits, with full coverage; nothing else
    names = np.array([*fs.names, "floor"], dtype=object)
    hit = ref_ids >= 0
    decoded = np.array([[lookup.get(float(v), "") for v in row] for row in ids[..., 0]], dtype=object)
    assert np.array_equal(decoded[hit], names[ref_ids[hit]])
    assert np.all(ids[~hit, 0] == 0) and np.array_equal(cov[..., 0], hit.astype(np.float32))
    assert not ids[..., 1:].any() and not cov[..., 1:].any()
    # a compositor's matte: sum of the coverage of the ranks holding the name's ID
    head = np.where(ids == manifest["head"], cov, 0).sum(axis=-1)
    assert np.array_equal(head > 0, ref_ids == 0) and head.sum() > 0
    if floor:
        assert np.array_equal(np.where(ids == manifest["floor"], cov, 0).sum(axis=-1) > 0, ref_ids == 16)


@pytest.mark.render
def test_read_exr_decodes_the_cryptomatte_like_the_specification(motion, tmp_path):
    files = render_sequence(motion, tmp_path, "side", W, H, frames=[1], workers=1, cryptomatte=True,
                            segment_ids=True, preview=False, progress=False)
    im = read_exr(files[0])
    _, _, manifest, ids, cov, _ = _spec_decode(files[0])
    layer = im.cryptomatte
    assert layer.name == "CryptoObject" and layer.manifest == manifest
    np.testing.assert_array_equal(layer.ids, ids)
    for k, seg in enumerate(walker.SEGMENTS):
        np.testing.assert_array_equal(layer.matte(seg) > 0, im.segment_id == k + 1)
    names = np.array(["", *walker.SEGMENTS, "floor"], dtype=object)
    assert np.array_equal(layer.names(), names[im.segment_id])


def test_cryptomatte_without_a_manifest_still_gives_mattes(tmp_path):
    ids = np.array([[0, 1], [2, 1]])
    p = write_exr(tmp_path / "f.exr", np.zeros((2, 2, 3)), cryptomatte=(ids, ["a", "b"]))
    im = read_exr(p)
    chans = {"CryptoObject00." + c: im.cryptomatte.ids[..., 0] * 0 for c in "RGBA"}
    chans["CryptoObject00.R"], chans["CryptoObject00.G"] = im.cryptomatte.ids[..., 0], im.cryptomatte.coverage[..., 0]
    attrs = {k: v for k, v in im.attributes.items() if not k.endswith("/manifest")}
    layer = cm.decode(chans, attrs)
    assert layer.manifest == {}
    np.testing.assert_array_equal(layer.matte("b"), (ids == 2).astype(np.float32))
    assert cm.decode(chans, {}) is None and cm.decode(chans, attrs, type_name="CryptoMaterial") is None
