"""Hostile files: ``Motion.load`` and ``read_exr`` refuse empty, truncated, foreign, corrupt and oversized files
with the errors they document (ValueError naming the path; FileNotFoundError, IsADirectoryError), before
allocating what a file merely declares, and every file that does load satisfies the Motion contract
(walker._contract). Hypothesis fuzzes truncation, byte flips and wrong member values (derandomized)."""

from __future__ import annotations

import io
import json
import os
import re
import resource
import struct
import tracemalloc
import zipfile
import zlib
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from mitsuba_scenes.exr import read_exr, write_exr
from walker import JOINT_GROUPS, PHASES, Motion

NOT_MOTION = r"is not a saved walker\.Motion \("
#: The joint variables of each group (independent of walker._contract).
SIZES = {"right_leg": 6, "left_leg": 6, "right_arm": 6, "left_arm": 6, "body": 3, "head": 3}
#: 200 derandomized examples (the profile of conftest.py); the fixtures only make files, so sharing them is safe.
FUZZ = settings(max_examples=200,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


def assert_contract(m: Motion) -> None:
    """The Motion contract, checked with plain NumPy (matrix products and determinants)."""
    F, S = len(m.times), len(m.segments)
    assert F >= 1 and m.times.shape == (F,) and m.times.dtype.kind in "fiu"
    assert np.all(np.isfinite(m.times)) and np.all(np.diff(m.times) > 0)
    assert S >= 1 and len(set(m.segments)) == S and all(isinstance(s, str) and s for s in m.segments)
    assert m.centers.shape == (F, S, 3) and np.all(np.isfinite(m.centers))
    assert m.semi_axes.shape in ((S, 3), (F, S, 3)) and np.all(np.isfinite(m.semi_axes) & (m.semi_axes > 0))
    for R, shape in ((m.rotations, (F, S, 3, 3)), (m.body[:, :3, :3], (F, 3, 3))):
        R = R.astype(np.float64)
        assert R.shape == shape and np.all(np.isfinite(R))
        assert np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(initial=0) <= 1e-6
        assert np.all(np.linalg.det(R) > 0)
    assert m.body.shape == (F, 4, 4) and np.allclose(m.body[:, 3], [0, 0, 0, 1], atol=1e-6, rtol=0)
    for k, v in m.joints.items():
        assert k in JOINT_GROUPS and v.shape == (F, SIZES[k]) and np.all(np.isfinite(v))
    for k, v in m.phase.items():
        assert k in ("right", "left") and v.shape == (F,) and v.dtype.kind in "iu"
        assert np.all((v >= 0) & (v < len(PHASES)))
    for k, v in m.contact.items():
        assert k in ("right", "left") and v.shape == (F,) and v.dtype == bool
    assert m.anchors is None or (m.anchors.shape == (S, 3) and np.all(np.isfinite(m.anchors)))
    json.dumps(dict(m.meta))


def _members(path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as npz:
        return {k: npz[k] for k in npz.files}


def _raw_zip(entries) -> bytes:
    """A zip written by hand from (name, method, stored bytes, declared size, crc) entries (no zip64)."""
    out, central = io.BytesIO(), []
    for name, method, data, size, crc in entries:
        offset, n = out.tell(), name.encode()
        out.write(struct.pack("<4s5H3I2H", b"PK\x03\x04", 20, 0, method, 0, 0, crc, len(data), size, len(n), 0))
        out.write(n + data)
        central.append(struct.pack("<4s6H3I5H2I", b"PK\x01\x02", 20, 20, 0, method, 0, 0, crc, len(data), size,
                                   len(n), 0, 0, 0, 0, 0, offset) + n)
    directory, start = b"".join(central), out.tell()
    out.write(directory + struct.pack("<4s4H2IH", b"PK\x05\x06", 0, 0, len(entries), len(entries),
                                      len(directory), start, 0))
    return out.getvalue()


def _zeros_deflated(n_mib: int) -> bytes:
    """A raw deflate stream of ``n_mib`` MiB of zeros, made from one MiB compressed once (a fresh compressor's
    output, fully flushed, is self-contained, so copies of it concatenate into one valid stream)."""
    c = zlib.compressobj(9, zlib.DEFLATED, -15)
    piece = c.compress(bytes(1 << 20)) + c.flush(zlib.Z_FULL_FLUSH)
    return piece * n_mib


def _stored_entries(path) -> list:
    with zipfile.ZipFile(path) as z:
        return [(i.filename, 0, z.read(i), i.file_size, i.CRC) for i in z.infolist()]


def _peak_bytes(fn) -> tuple[int, object]:
    """(peak bytes traced by tracemalloc while ``fn()`` ran, what it raised or returned)."""
    tracemalloc.start()
    try:
        try:
            out = fn()
        except ValueError as exc:
            out = exc
        return tracemalloc.get_traced_memory()[1], out
    finally:
        tracemalloc.stop()


@pytest.fixture
def saved(synthetic_motion, tmp_path):
    """(the motion, its file) for a 3-frame synthetic motion (17.6 kB)."""
    m = synthetic_motion(n_frames=3)
    return m, m.save(tmp_path / "m.npz")


# --- the observed failures, one by one --------------------------------------------------------------------------
def test_truncated_empty_and_foreign_files_are_value_errors(saved, tmp_path):
    _, path = saved
    raw = path.read_bytes()
    cases = {"truncated.npz": (raw[: len(raw) // 2], "not a zip archive or a truncated one"),
             "empty.npz": (b"", "the file is empty"),
             "text.npz": (b"hello\n", "not a zip archive")}
    for name, (data, match) in cases.items():
        (tmp_path / name).write_bytes(data)
        with pytest.raises(ValueError, match=NOT_MOTION + match):
            Motion.load(tmp_path / name)
    np.save(tmp_path / "times.npy", np.arange(3.0))
    with pytest.raises(ValueError, match=NOT_MOTION + "not a zip archive"):
        Motion.load(tmp_path / "times.npy")
    with zipfile.ZipFile(tmp_path / "readme.npz", "w") as z:
        z.writestr("readme.txt", "hello")
    with pytest.raises(ValueError, match=NOT_MOTION + "member 'readme.txt' is not a .npy array"):
        Motion.load(tmp_path / "readme.npz")
    with pytest.raises(IsADirectoryError):
        Motion.load(tmp_path)
    with pytest.raises(FileNotFoundError):
        Motion.load(tmp_path / "absent.npz")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_a_fifo_is_refused_without_blocking(tmp_path):
    os.mkfifo(tmp_path / "pipe.npz")
    with pytest.raises(ValueError, match=NOT_MOTION + "not a regular file"):
        Motion.load(tmp_path / "pipe.npz")
    with pytest.raises(ValueError, match="is not a regular file"):
        read_exr(tmp_path / "pipe.npz")


@pytest.mark.parametrize("text, match", [
    ("[" * 100_000 + "]" * 100_000, "meta_json is not valid JSON: maximum recursion depth"),
    ('{"a": ' * 40 + "1" + "}" * 40, "meta_json: its JSON nests deeper than 32 levels"),
    ("[1, 2]", "meta_json must hold a JSON object, got list"),
    ('{"n": ' + "9" * 5000 + "}", "meta_json is not valid JSON: Exceeds the limit"),
    ("{'single': 'quotes'}", "meta_json is not valid JSON"),
])
def test_bad_meta_json_is_refused(saved, tmp_path, text, match):
    arrays = _members(saved[1])
    arrays["meta_json"] = np.array(text)
    np.savez(tmp_path / "bad.npz", **arrays)
    with pytest.raises(ValueError, match=NOT_MOTION + match):
        Motion.load(tmp_path / "bad.npz")


def test_save_refuses_meta_that_load_would_refuse(saved, tmp_path):
    m, _ = saved
    deep: dict = {}
    for _ in range(40):
        deep = {"a": deep}
    with pytest.raises(ValueError, match="meta must be loadable again: its JSON nests deeper than 32"):
        replace(m, meta=deep).save(tmp_path / "deep.npz")
    assert not (tmp_path / "deep.npz").exists()


def _npy(header: dict, data: bytes = b"") -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, header)
    return buf.getvalue() + data


@pytest.mark.parametrize("header, match", [
    ({"descr": "<f8", "fortran_order": False, "shape": (10**12, 16, 3)},
     r"declares shape \(1000000000000, 16, 3\)"),
    ({"descr": "<f8", "fortran_order": False, "shape": (-3, -1)}, r"declares the negative shape \(-3, -1\)"),
    ({"descr": [("a", "<f8")], "fortran_order": False, "shape": (3,)}, "only plain numbers and strings"),
    ({"descr": "|O", "fortran_order": False, "shape": (3,)}, "holds dtype object"),
])
def test_lying_or_odd_headers_are_refused_before_allocating(saved, tmp_path, header, match):
    entries = [e for e in _stored_entries(saved[1]) if e[0] != "centers.npy"]
    npy = _npy(header, bytes(24))
    entries.append(("centers.npy", 0, npy, len(npy), zlib.crc32(npy)))
    (tmp_path / "huge.npz").write_bytes(_raw_zip(entries))
    peak, exc = _peak_bytes(lambda: Motion.load(tmp_path / "huge.npz"))
    assert isinstance(exc, ValueError) and re.search(NOT_MOTION + "member 'centers.npy' .*" + match, str(exc)), exc
    assert peak < 1 << 20, f"{peak} bytes traced"


def test_a_zip_bomb_is_refused_from_its_directory(saved, tmp_path):
    """A .npy header of 1.1 GiB of float64 rotations (2**20 frames) and its zeros, deflated to 1.2 MB:
    refused before one byte is inflated (its CRC is never needed, so it is not computed)."""
    entries = [e for e in _stored_entries(saved[1]) if e[0] != "rotations.npy"]
    header = _npy({"descr": "<f8", "fortran_order": False, "shape": (1 << 20, 16, 3, 3)})
    c = zlib.compressobj(9, zlib.DEFLATED, -15)
    stream = c.compress(header) + c.flush(zlib.Z_FULL_FLUSH) + _zeros_deflated(1152) + b"\x03\x00"
    entries.append(("rotations.npy", zipfile.ZIP_DEFLATED, stream, len(header) + (1152 << 20), 0))
    (tmp_path / "bomb.npz").write_bytes(_raw_zip(entries))
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    peak, exc = _peak_bytes(lambda: Motion.load(tmp_path / "bomb.npz"))
    assert isinstance(exc, ValueError) and "declare 12079" in str(exc) and "refused unread" in str(exc), exc
    assert peak < 1 << 20, f"{peak} bytes traced"
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss < 64 << 10  # KiB: no 1.1 GiB spike


def test_a_small_bomb_is_refused_by_the_ratio(tmp_path):
    """64 MiB of zeros in a 63 kB file: under the 1 GiB cap, over 1000:1."""
    stream = _zeros_deflated(64) + b"\x03\x00"
    (tmp_path / "ratio.npz").write_bytes(_raw_zip([("times.npy", zipfile.ZIP_DEFLATED, stream, 64 << 20, 0)]))
    assert (64 << 20) > 1000 * (tmp_path / "ratio.npz").stat().st_size, "this zlib packs zeros less than 1000:1"
    peak, exc = _peak_bytes(lambda: Motion.load(tmp_path / "ratio.npz"))
    assert isinstance(exc, ValueError) and "1000 times the file's" in str(exc), exc
    assert peak < 1 << 20


def test_a_member_inflating_beyond_its_size_is_read_only_up_to_it(saved, tmp_path):
    """times.npy declares its 152 bytes but its stream goes on with 1 GiB of zeros: never inflated."""
    m, path = saved
    entries = _stored_entries(path)
    k = next(i for i, e in enumerate(entries) if e[0] == "times.npy")
    name, _, npy, size, crc = entries[k]
    c = zlib.compressobj(9, zlib.DEFLATED, -15)
    stream = c.compress(npy) + c.flush(zlib.Z_FULL_FLUSH) + _zeros_deflated(1024) + b"\x03\x00"
    entries[k] = (name, zipfile.ZIP_DEFLATED, stream, size, crc)
    (tmp_path / "long.npz").write_bytes(_raw_zip(entries))
    assert zlib.decompressobj(-15).decompress(stream[:len(stream) // 1024], len(npy)) == npy  # a real stream
    peak, back = _peak_bytes(lambda: Motion.load(tmp_path / "long.npz"))
    assert isinstance(back, Motion) and np.array_equal(back.times, m.times)
    assert peak < 4 << 20


def test_a_crowded_central_directory_is_refused_before_parsing(tmp_path):
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for i in range(2000):
            z.writestr(f"a{i}.npy", b"")
    (tmp_path / "many.npz").write_bytes(buf.getvalue())
    with pytest.raises(ValueError, match=NOT_MOTION + "its central directory declares 2000 members"):
        Motion.load(tmp_path / "many.npz")


def _set(key, index, value):
    def mutate(a):
        arr = a[key].astype(np.result_type(a[key], type(value))) if isinstance(value, float) else a[key].copy()
        arr[index] = value
        a[key] = arr
    return mutate


def _put(key, value):
    def mutate(a):
        a[key] = value(a[key]) if callable(value) else value
    return mutate


def _layout(group, keys):
    def mutate(a):
        layout = json.loads(str(a["layout_json"]))
        layout[group] = keys
        a["layout_json"] = np.array(json.dumps(layout))
    return mutate


def _repeat(a):
    a["times"] = a["times"].copy()
    a["times"][17] = a["times"][16]


#: (mutation of the saved arrays of a 26-frame synthetic motion, what the error must say)
CONTRACT_CASES = {
    "nan times": (_set("times", 2, np.nan), r"motion\.times must be finite \(no NaN or inf\), got nan at frame 2"),
    "decreasing times": (_set("times", 17, 0.5), r"strictly increasing, got a decrease at frame 17 \(0.5 s after"),
    "repeated times": (_repeat, "strictly increasing, got a repeat at frame 17"),
    "2-D times": (_put("times", lambda t: t[:, None]), r"motion\.times must have shape \(n,\), got \(26, 1\)"),
    "bool times": (_put("times", lambda t: t > 0), r"motion\.times must hold real numbers.*got dtype bool"),
    "nan centers": (_set("centers", (1, 1, 0), np.nan), "centers must be finite.*nan at frame 1, segment 'chest'"),
    "complex centers": (_put("centers", lambda c: c + 0j), r"centers must hold real numbers.*complex128"),
    "nan body": (_set("body", (4, 0, 3), np.nan), r"motion\.body must be finite.*frame 4, index \[0, 3\]"),
    "body last row": (_set("body", (5, 3, 0), 0.5),
                      r"last row \[0, 0, 0, 1\], got \[0.5, 0.0, 0.0, 1.0\] at frame 5"),
    "scaled body": (_put("body", lambda b: b * np.r_[2.0, 2, 2, 1][:, None]),
                    r"motion\.body must be rotation matrices.*at frame 0"),
    "inf semi_axes": (_set("semi_axes", (0, 2), np.inf), r"semi_axes must be finite and positive.*inf at segment"),
    "zero semi_axes": (_set("semi_axes", (3, 1), 0.0), r"got 0.0 at segment 'waist', index \[1\]"),
    "semi_axes shape": (_put("semi_axes", lambda s: s[:15]), r"motion\.semi_axes must have shape \(16, 3\) or"),
    "nan rotations": (_set("rotations", (2, 5, 0, 0), np.nan), r"motion\.rotations must be finite"),
    "scaled rotation": (_set("rotations", (2, 5, 0, 0), 3.0), r"rotations must be rotation matrices.*frame 2, "
                                                                r"segment 'right_forearm'"),
    "mirrored rotations": (_put("rotations", lambda r: -r), r"rotation matrices.*det = -1"),
    "joints of shape (3,)": (_put("joints.head", np.zeros(3)),
                             r"motion\.joints\['head'\] must have shape \(26, 3\), got \(3,\)"),
    "joints of 5": (_put("joints.right_leg", np.zeros((26, 5))),
                    r"joints\['right_leg'\] must have shape \(26, 6\)"),
    "nan joints": (_set("joints.left_arm", (7, 2), np.nan), r"joints\['left_arm'\] must be finite.*frame 7"),
    "phase 7": (_set("phase.right", 2, 7), r"phase\['right'\] must hold leg-phase labels 0..3, got 7 at frame 2"),
    "phase floats": (_put("phase.left", lambda p: p * 1.0),
                     r"phase\['left'\] must hold integers, got dtype float64"),
    "contact ints": (_put("contact.left", lambda c: c.astype(int)), r"contact\['left'\] must hold bools"),
    "nan anchors": (_set("anchors", (9, 1), np.nan), "anchors must be finite.*segment 'left_hand', index"),
    "duplicate segments": (_put("segments", lambda s: np.r_[s[:15], s[:1]]), "segments must be distinct"),
    "empty segment": (_set("segments", 4, ""), "segments must be one or more non-empty strings"),
    "unknown joint group": (_layout("joints", ["tail"]), r"layout_json\['joints'\] must list distinct names"),
    "unknown side": (_layout("phase", ["middle"]), r"layout_json\['phase'\] must list distinct names"),
    "extra member": (_put("extra", np.zeros(3)), r"unexpected arrays \['extra'\]"),
    "no frames": (lambda a: a.update({k: v[:0] for k, v in a.items() if k.split(".")[0] in
                                      ("times", "centers", "rotations", "body", "joints", "phase", "contact")}),
                  r"motion\.times must have shape \(F,\) with F >= 1 frames, got \(0,\)"),
    "format": (_put("format", np.array("walker.Motion/2")),
               "format 'walker.Motion/2', expected 'walker.Motion/1'"),
}


@pytest.mark.parametrize("case", sorted(CONTRACT_CASES))
def test_contract_violations_in_files_are_named(synthetic_motion, tmp_path, case):
    mutate, match = CONTRACT_CASES[case]
    arrays = _members(synthetic_motion(n_frames=26).save(tmp_path / "m.npz"))
    mutate(arrays)
    np.savez(tmp_path / "bad.npz", **arrays)
    with pytest.raises(ValueError, match=NOT_MOTION + ".*" + match):
        Motion.load(tmp_path / "bad.npz")


@pytest.mark.parametrize("field, value, match", [
    ("times", lambda m: np.r_[m.times[:3], m.times[2] - 1, m.times[4:]], "decrease at frame 3"),
    ("times", lambda m: list(m.times), "motion.times must be a NumPy array, got list"),
    ("body", lambda m: np.where(np.arange(4) == 3, np.nan, m.body), r"motion\.body must be finite"),
    ("semi_axes", lambda m: np.where(True, np.inf, m.semi_axes), "semi_axes must be finite and positive"),
    ("joints", lambda m: {**m.joints, "head": np.zeros(3)}, r"joints\['head'\] must have shape \(6, 3\)"),
    ("joints", lambda m: {**m.joints, "tail": np.zeros((6, 2))}, "motion.joints keys must be among"),
    ("phase", lambda m: {"right": np.full(6, -1)}, "labels 0..3, got -1 at frame 0"),
    ("segments", lambda m: ("a",) * 16, "segments must be distinct"),
    ("meta", lambda m: {1: "x"}, "meta must be a mapping with string keys"),
    ("anchors", lambda m: m.anchors[:, :2], r"anchors must have shape \(16, 3\)"),
])
def test_contract_violations_in_construction_are_named(synthetic_motion, field, value, match):
    m = synthetic_motion(n_frames=6)
    with pytest.raises(ValueError, match=match):
        replace(m, **{field: value(m)})


# --- fuzz ------------------------------------------------------------------------------------------------------
def _load_or_refuse(path):
    """The loaded Motion, or None for a ValueError that names the file as no walker.Motion."""
    try:
        m = Motion.load(path)
    except ValueError as exc:
        assert str(exc).startswith(repr(str(path)) + " is not a saved walker.Motion ("), exc
        event("refused: " + re.sub(r"[\d']+.*", "", str(exc).split(" (", 1)[1])[:40])
        return None
    event("loaded")
    return m


@FUZZ
@given(data=st.data())
def test_fuzz_truncated_motion_files(saved, tmp_path, data):
    """The file cut short, or a slice cut out of it."""
    raw = saved[1].read_bytes()
    start = data.draw(st.integers(0, len(raw) - 1))
    stop = data.draw(st.sampled_from([len(raw), start + 1, start + 22, start + data.draw(st.integers(1, 999))]))
    (tmp_path / "cut.npz").write_bytes(raw[:start] + raw[stop:])
    back = _load_or_refuse(tmp_path / "cut.npz")
    if back is not None:
        assert stop < len(raw), "a truncated file loaded"
        assert_contract(back)


@FUZZ
@given(data=st.data())
def test_fuzz_byte_flips_in_motion_files(saved, tmp_path, data):
    m, path = saved
    raw = bytearray(path.read_bytes())
    flips = data.draw(st.lists(st.tuples(st.integers(0, len(raw) - 1), st.integers(1, 255)), min_size=1,
                               max_size=4))
    for i, x in flips:
        raw[i] ^= x
    (tmp_path / "flip.npz").write_bytes(bytes(raw))
    back = _load_or_refuse(tmp_path / "flip.npz")
    if back is not None:  # a flip in zip fields the reader does not use: the same motion
        assert_contract(back)
        assert all(np.array_equal(getattr(back, f), getattr(m, f)) for f in ("times", "centers", "rotations"))


_SPECIAL = st.sampled_from([np.nan, np.inf, -np.inf, 0.0, -1.0, 1e300, 7.0, 0.5])
_DTYPES = st.sampled_from(["<f8", "<f4", "<f2", ">f8", "<i8", "<u1", "|b1", "<c16", "<U3", "<M8[s]"])


@FUZZ
@given(data=st.data())
def test_fuzz_wrong_member_values(saved, tmp_path, data):
    """One member replaced: a special value somewhere, another dtype, another shape, or a random array."""
    arrays = _members(saved[1])
    key = data.draw(st.sampled_from(sorted(arrays)))
    a = arrays[key]
    how = data.draw(st.sampled_from(["value", "dtype", "shape", "random"]))
    if how == "value" and a.size and a.dtype.kind in "fiub":
        a = a.astype(np.float64)
        a.flat[data.draw(st.integers(0, a.size - 1))] = data.draw(_SPECIAL)
    elif how == "dtype":
        a = a.astype(data.draw(_DTYPES)) if a.dtype.kind != "U" else np.zeros(a.shape)
    elif how == "shape":
        a = a.reshape(-1)[: data.draw(st.integers(0, max(a.size - 1, 0)))]
    elif how == "random":
        shape = tuple(data.draw(st.lists(st.integers(0, 4), max_size=4)))
        a = np.random.default_rng(data.draw(st.integers(0, 99))).normal(size=shape).astype(data.draw(_DTYPES))
    arrays[key] = a
    np.savez(tmp_path / "wrong.npz", **arrays)
    back = _load_or_refuse(tmp_path / "wrong.npz")
    if back is not None:
        assert_contract(back)


@pytest.fixture
def exr_file(tmp_path):
    rng = np.random.default_rng(0)
    ids = np.arange(72).reshape(8, 9) % 3
    return write_exr(tmp_path / "f.exr", rng.random((8, 9, 3)), alpha=np.ones((8, 9)), depth=np.ones((8, 9)),
                     segment_id=ids, cryptomatte=(ids, ["a", "b"]), attributes={"frame": 3})


def _read_or_refuse(path):
    try:
        im = read_exr(path)
    except ValueError as exc:
        assert repr(str(path)) in str(exc), exc
        event("refused: " + str(exc).split("' ", 1)[1][:30])
        return None
    event("loaded")
    hw = im.rgb.shape[:2]
    assert im.rgb.dtype == np.float32 and im.rgb.shape == (*hw, 3)
    for arr, dtype in ((im.alpha, np.float32), (im.depth, np.float32), (im.segment_id, np.uint32)):
        assert arr is None or (arr.shape == hw and arr.dtype == dtype)
    return im


@FUZZ
@given(data=st.data())
def test_fuzz_truncated_exr_files(exr_file, tmp_path, data):
    raw = exr_file.read_bytes()
    (tmp_path / "cut.exr").write_bytes(raw[: data.draw(st.integers(0, len(raw) - 1))])
    assert _read_or_refuse(tmp_path / "cut.exr") is None


@FUZZ
@given(data=st.data())
def test_fuzz_byte_flips_in_exr_files(exr_file, tmp_path, data):
    raw = bytearray(exr_file.read_bytes())
    for i, x in data.draw(st.lists(st.tuples(st.integers(0, len(raw) - 1), st.integers(1, 255)), min_size=1,
                                   max_size=4)):
        raw[i] ^= x
    (tmp_path / "flip.exr").write_bytes(bytes(raw))
    _read_or_refuse(tmp_path / "flip.exr")  # EXR has no checksums: pixels may change, the structure may not
