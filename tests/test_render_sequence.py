"""render_sequence end to end at tiny sizes: EXR content, previews, workers, sweeps, no half-written output."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import mitsuba_scenes.render as render_mod
from mitsuba_scenes import reference
from mitsuba_scenes.exr import read_exr
from mitsuba_scenes.mitsuba import render_frame
from mitsuba_scenes.preview import to_srgb8
from mitsuba_scenes.render import (PREVIEW_NAMES, default_workers, frame_filename, render_sequence,
                                   strobe_scene)
from mitsuba_scenes.scene import describe
from mitsuba_scenes.sweeps import OrbitShot, Sweep, ViewShot

pytestmark = pytest.mark.render

W, H = 64, 48


@pytest.fixture(scope="module")
def motion():
    import walker

    return walker.walk(walker.HumanModel(), 1.3, 1, samples_per_step=25)


def _names(paths):
    return [p.name for p in paths]


def _exr_names(n, frames):
    return [frame_filename(f, n) for f in frames]


@pytest.fixture(scope="module")
def serial_run(motion, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    return out, render_sequence(motion, out, "45", W, H, frames=[0, 1, 2], workers=1, progress=False)


def test_files_written_and_returned(motion, serial_run):
    out, files = serial_run
    want = _exr_names(motion.n_frames, [0, 1, 2]) + list(PREVIEW_NAMES.values())
    assert _names(files) == want
    assert sorted(p.name for p in out.iterdir()) == sorted(want)  # nothing else (no temporary files)


def test_exr_frames_are_the_mitsuba_renders_with_attributes(motion, serial_run):
    out, _ = serial_run
    for f in (0, 2):
        im = read_exr(out / frame_filename(f, motion.n_frames))
        fs = describe(motion, f, "45", W, H)
        assert im.rgb.tobytes() == render_frame(fs).tobytes()
        a = im.attributes
        assert a["frame"] == f and a["view"] == "45"
        assert a["time_s"] == float(np.float32(motion.times[f]))
        np.testing.assert_array_equal(a["camera_eye"], fs.camera.eye)
        np.testing.assert_array_equal(a["camera_target"], fs.camera.target)
        assert a["camera_fov_deg"][0] == fs.camera.fov_deg
        assert a["motion_frames"] == motion.n_frames and isinstance(a["walker_version"], str)
        assert im.depth is None and im.segment_id is None


def test_previews_are_valid_images_of_the_right_size(motion, serial_run):
    out, _ = serial_run
    with Image.open(out / "preview.png") as im:
        assert im.format == "PNG" and im.size == (W, H)
        middle = render_frame(describe(motion, 1, "45", W, H))
        assert np.array_equal(np.asarray(im.convert("RGB")), to_srgb8(middle))
    with Image.open(out / "sequence.gif") as im:
        assert im.format == "GIF" and im.size == (W, H) and im.n_frames == 3
    with Image.open(out / "strobe.png") as im:
        assert im.format == "PNG" and im.size == (W, H)
        strobe = strobe_scene(motion, [0, 1, 2], "45", W, H)
        assert strobe.n_shapes == 3 * 16 and strobe.names[16] == "head@1"
        assert np.array_equal(np.asarray(im.convert("RGB")), to_srgb8(render_frame(strobe)))


def test_strobe_uses_one_fixed_camera_and_several_poses(motion):
    s = strobe_scene(motion, [0, motion.n_frames - 1], "side", W, H)
    fixed = describe(motion, 0, "side", W, H, track=False).camera
    np.testing.assert_array_equal(s.camera.eye, fixed.eye)
    np.testing.assert_array_equal(s.centers[:16], motion.centers[0])
    np.testing.assert_array_equal(s.centers[16:], motion.centers[-1])


def test_two_workers_give_identical_frames(motion, serial_run, tmp_path):
    out1, files1 = serial_run
    files2 = render_sequence(motion, tmp_path, "45", W, H, frames=[0, 1, 2], workers=2, progress=False)
    assert _names(files2) == _names(files1)
    for p1, p2 in zip(files1, files2):
        if p1.suffix == ".exr":
            a, b = read_exr(p1), read_exr(p2)
            assert a.rgb.tobytes() == b.rgb.tobytes(), p1.name
            assert a.attributes.keys() == b.attributes.keys()
        else:
            assert p1.read_bytes() == p2.read_bytes(), p1.name


def test_depth_and_segment_ids_match_the_analytic_tracer(motion, tmp_path):
    files = render_sequence(motion, tmp_path, "side", W, H, frames=[1], workers=1, depth=True,
                            segment_ids=True, preview=False, progress=False)
    assert _names(files) == _exr_names(motion.n_frames, [1])
    im = read_exr(files[0])
    fs = describe(motion, 1, "side", W, H)
    ref = reference.render(fs)
    f = fs.camera.basis()[0]
    z = np.where(np.isfinite(ref.depth), ref.depth * (fs.camera.rays() @ f), np.inf)
    assert np.array_equal(np.isinf(im.depth), np.isinf(z))
    # Z = distance along the ray x cos(angle to the optical axis); the two float64 routes to the cosine
    # differ by rounding only, far below the float32 storage step (rtol 6e-8)
    np.testing.assert_allclose(im.depth[np.isfinite(z)], z[np.isfinite(z)], rtol=2e-7, atol=0)
    assert np.array_equal(im.segment_id, (ref.segment_id + 1).astype(np.uint32))
    assert im.attributes["segment_names"] == [*fs.names, "floor"]
    figure = (im.segment_id >= 1) & (im.segment_id <= 16)
    assert figure.sum() > 50
    assert np.all(im.rgb[im.segment_id == 0] == 0)  # background is black in the render too
    assert np.mean(im.rgb[figure].max(axis=-1) > 0) > 0.99  # figure pixels are lit (light at the eye)


def test_existing_outputs_are_kept_unless_overwrite(motion, tmp_path):
    files = render_sequence(motion, tmp_path, "45", W, H, frames=[0], workers=1, progress=False)
    before = {p.name: p.read_bytes() for p in files}
    with pytest.raises(FileExistsError, match="overwrite=True"):
        render_sequence(motion, tmp_path, "side", W, H, frames=[0], workers=1, progress=False)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
    files = render_sequence(motion, tmp_path, "side", W, H, frames=[0], workers=1, progress=False,
                            overwrite=True)
    assert read_exr(files[0]).attributes["view"] == "side"


@pytest.fixture
def no_render(monkeypatch):
    def fail(*args, **kwargs):
        raise AssertionError("rendering started before validation finished")

    monkeypatch.setattr(render_mod, "_render_job", fail)
    monkeypatch.setattr(render_mod, "_render_strobe", fail)


@pytest.mark.parametrize("kwargs, exc, match", [
    ({"frames": [0, 99]}, ValueError, r"frames must be an integer in \[0, "),
    ({"frames": [1, 1]}, ValueError, "frames must not repeat"),
    ({"frames": []}, ValueError, "frames must hold at least one"),
    ({"view": "top"}, ValueError, "view must be one of '45', 'side', 'front'"),
    ({"width": 0}, ValueError, r"width must be an integer in \[1, 16384\]"),
    ({"workers": 0}, ValueError, "workers must be an integer"),
    ({"colour": 1}, ValueError, r"unknown option\(s\) \['colour'\]"),
    ({"compression": "jpeg"}, ValueError, "compression must be one of"),
    ({"view": Sweep((ViewShot("45", frames=2),)), "frames": [0, 1, 2]}, ValueError,
     "frames has 3 entries but sweep"),
])
def test_bad_input_is_refused_before_anything_is_written(motion, tmp_path, no_render, kwargs, exc, match):
    out = tmp_path / "out"
    args = {"view": "45", "width": W, "height": H, "frames": [0], **kwargs}
    with pytest.raises(exc, match=match):
        render_sequence(motion, out, args.pop("view"), args.pop("width"), args.pop("height"),
                        args.pop("frames"), progress=False, **args)
    assert not out.exists()


def test_an_existing_preview_blocks_the_whole_run(motion, tmp_path, no_render):
    (tmp_path / "strobe.png").write_bytes(b"mine")
    with pytest.raises(FileExistsError, match="strobe.png"):
        render_sequence(motion, tmp_path, "45", W, H, frames=[0, 1], progress=False)
    assert [p.name for p in tmp_path.iterdir()] == ["strobe.png"]


def test_unusable_out_dir(motion, tmp_path, no_render):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(NotADirectoryError, match="not a folder"):
        render_sequence(motion, f, "45", W, H, frames=[0], progress=False)


def test_a_failure_mid_sequence_removes_what_this_call_wrote(motion, tmp_path, monkeypatch):
    (tmp_path / "notes.txt").write_text("keep me")
    calls = []
    real = render_mod._render_job

    def flaky(job):
        calls.append(job.path)
        if len(calls) == 2:
            raise RuntimeError("renderer crashed")
        return real(job)

    monkeypatch.setattr(render_mod, "_render_job", flaky)
    with pytest.raises(RuntimeError, match="renderer crashed"):
        render_sequence(motion, tmp_path, "45", W, H, frames=[0, 1, 2], workers=1, progress=False)
    assert len(calls) == 2
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


def test_sweep_views_per_frame(motion, tmp_path):
    sweep = Sweep((ViewShot("side", frames=1), OrbitShot(0, 90, elevation_deg=5, distance_m=4.0, frames=2)))
    files = render_sequence(motion, tmp_path, sweep, W, H, workers=1, preview=False, progress=False)
    assert _names(files) == _exr_names(motion.n_frames, [0, 1, 2])
    heads = [read_exr(p).attributes for p in files]
    assert [h["view"] for h in heads] == ["side", "orbit", "orbit"]
    for k, az in ((1, 0.0), (2, 90.0)):
        cam = describe(motion, k, "45", W, H, azimuth_deg=az, elevation_deg=5, distance_m=4.0).camera
        np.testing.assert_array_equal(heads[k]["camera_eye"], cam.eye)


def test_frames_are_named_by_motion_index(motion, tmp_path):
    files = render_sequence(motion, tmp_path, "front", W, H, frames=[3, 0], workers=1, preview=False,
                            progress=False)
    assert _names(files) == _exr_names(motion.n_frames, [3, 0])
    assert read_exr(files[0]).attributes["frame"] == 3


@pytest.mark.parametrize("cores, n_frames, size, want", [
    (4, 100, (640, 480), 4),   # enough work: one single-threaded worker per core
    (4, 3, (3840, 2160), 3),   # no more workers than frames
    (4, 3, (640, 480), 1),     # too little work to pay for starting a pool
    (4, 100, (32, 24), 1),
    (1, 100, (640, 480), 1),   # one core: render in this process
    (None, 100, (640, 480), 1),  # os.cpu_count() unknown
])
def test_default_workers_choice(monkeypatch, cores, n_frames, size, want):
    monkeypatch.setattr(render_mod.os, "cpu_count", lambda: cores)
    assert default_workers(n_frames, *size) == want


def test_frame_filenames_are_padded_to_the_motion_length():
    assert frame_filename(7, 100) == "frame_0007.exr" and frame_filename(7, 20000) == "frame_00007.exr"


def test_pool_failure_records_every_file_it_wrote(motion, tmp_path):
    """After a worker fails, each file on disk is in ``results`` (so render_sequence can remove it)."""
    fs = describe(motion, 0, "45", 16, 12)
    ok = [render_mod._Job(fs, str(tmp_path / f"{k}.exr"), {}, False, False, False, None, "zip", False)
          for k in range(5)]
    bad = dataclasses.replace(ok[0], path=str(tmp_path / "missing" / "b.exr"))
    jobs = ok[:2] + [bad] + ok[2:]
    results = [None] * len(jobs)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        render_mod._run_pool(jobs, None, 2, results, None)
    assert results[2] is None
    on_disk = {p.name for p in tmp_path.glob("*.exr")}
    assert on_disk == {Path(r.path).name for r in results if r is not None}


def test_explicit_camera_views_and_one_image_size(motion, tmp_path):
    from mitsuba_scenes.cameras import Camera

    cam = Camera([4.0, -3.0, 1.5], [0.5, 0.0, 0.9], [0, 0, 1], 45.0, 40, 30)
    files = render_sequence(motion, tmp_path / "a", cam, frames=[0, 1], workers=1, progress=False)
    assert read_exr(files[0]).rgb.shape == (30, 40, 3) and read_exr(files[0]).attributes["view"] == "custom"
    with Image.open(tmp_path / "a" / "sequence.gif") as im:
        assert im.size == (40, 30)
    mixed = Sweep((ViewShot(cam, frames=1), ViewShot("45", frames=1)))
    with pytest.raises(ValueError, match="all frames must have one image size, got 40x30, 64x48"):
        render_sequence(motion, tmp_path / "b", mixed, W, H, progress=False)
    assert not (tmp_path / "b").exists()


def test_long_sequences_get_a_subsampled_real_time_gif(motion, tmp_path, monkeypatch):
    monkeypatch.setattr(render_mod, "GIF_MAX_FRAMES", 2)
    render_sequence(motion, tmp_path, "45", 16, 12, frames=range(5), workers=1, progress=False)
    dt = float(np.median(np.diff(motion.times)))
    with Image.open(tmp_path / "sequence.gif") as im:
        assert im.n_frames == 2  # frames 0 and 3 (every 3rd frame)
        assert im.info["duration"] == int(round(1000 * 3 * dt / 10)) * 10


def test_strobe_poses_of_a_walk_from_and_into_standing():
    """One pose in each standing hold, the others spread over the walking (not several of the same stance)."""
    from mitsuba_scenes.strobe import strobe_frames as _strobe_frames

    assert _strobe_frames(list(range(101)), 6) == [0, 20, 40, 60, 80, 100]
    both = _strobe_frames(list(range(170)), 6, (22, 22))
    assert both[0] == 0 and both[-1] == 169 and all(22 <= f < 148 for f in both[1:-1]) and len(both) == 6
    start = _strobe_frames(list(range(170)), 6, (22, 0))
    assert start[0] == 0 and start[-1] == 169 and all(f >= 22 for f in start[1:])
