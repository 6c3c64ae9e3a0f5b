"""render_sequence end to end at tiny sizes: EXR content, previews, workers, sweeps, no half-written output."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import mitsuba_scenes.render as render_mod
from mitsuba_scenes import reference
from mitsuba_scenes.job import MANIFEST_NAME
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
    return out, render_sequence(motion, out, "45", W, H, frames=[0, 1, 2], workers=1, progress=False, half=False)


def test_files_written_and_returned(motion, serial_run):
    out, files = serial_run
    want = _exr_names(motion.n_frames, [0, 1, 2]) + list(PREVIEW_NAMES.values())
    assert _names(files) == want
    assert sorted(p.name for p in out.iterdir()) == sorted([*want, MANIFEST_NAME])  # no temporaries, no lock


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
    files2 = render_sequence(motion, tmp_path, "45", W, H, frames=[0, 1, 2], workers=2, progress=False, half=False)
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
    render_sequence(motion, tmp_path, "45", W, H, frames=[0], workers=1, progress=False)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    with pytest.raises(FileExistsError, match=r"another job \(view 45 there, side here\).*overwrite=True"):
        render_sequence(motion, tmp_path, "side", W, H, frames=[0], workers=1, progress=False)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
    files = render_sequence(motion, tmp_path, "side", W, H, frames=[0], workers=1, progress=False,
                            overwrite=True)
    assert read_exr(files[0]).attributes["view"] == "side"


@pytest.fixture
def no_render(monkeypatch):
    def fail(*args, **kwargs):
        raise AssertionError("rendering started before validation finished")

    monkeypatch.setattr(render_mod.worker, "render_job", fail)
    monkeypatch.setattr(render_mod.worker, "render_strobe", fail)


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


def test_a_failure_mid_sequence_keeps_the_finished_frames(motion, tmp_path, monkeypatch):
    (tmp_path / "notes.txt").write_text("keep me")
    calls = []
    real = render_mod.worker.render_job

    def flaky(job):
        calls.append(job.path)
        if len(calls) == 2:
            raise RuntimeError("renderer crashed")
        return real(job)

    monkeypatch.setattr(render_mod.worker, "render_job", flaky)
    with pytest.raises(RuntimeError, match="renderer crashed") as info:
        render_sequence(motion, tmp_path, "45", W, H, frames=[0, 1, 2], workers=1, progress=False)
    assert len(calls) == 2 and (info.value.frames_kept, info.value.frames_total) == (1, 3)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frame_0000.exr", "notes.txt", MANIFEST_NAME]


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


# --- the caller's Mitsuba variant and log level ------------------------------------------------------------------
@pytest.fixture
def caller_state(mitsuba_variant):
    """Yields ``mi`` (scalar_rgb selected); afterwards the variant and log level are put back as they were."""
    mi = mitsuba_variant
    before = mi.variant(), mi.log_level()
    yield mi
    mi.set_variant(before[0])
    mi.set_log_level(before[1])


def _become_another_caller(mi):
    mi.set_variant("scalar_spectral")
    mi.set_log_level(mi.LogLevel.Debug)
    return "scalar_spectral", mi.LogLevel.Debug


def test_render_frame_leaves_the_callers_variant_and_log_level(motion, caller_state):
    mi = caller_state
    fs = describe(motion, 1, "45", W, H)
    ref = render_frame(fs)  # in scalar_rgb
    state = _become_another_caller(mi)
    img = render_frame(fs)
    assert (mi.variant(), mi.log_level()) == state
    assert img.tobytes() == ref.tobytes()  # still the scalar_rgb image


def test_render_sequence_leaves_the_callers_variant_and_log_level(motion, caller_state, tmp_path):
    mi = caller_state
    ref = [render_frame(describe(motion, f, "45", W, H)) for f in (0, 1)]
    state = _become_another_caller(mi)
    files = render_sequence(motion, tmp_path, "45", W, H, frames=[0, 1], workers=1, progress=False, half=False)
    assert (mi.variant(), mi.log_level()) == state
    assert [read_exr(p).rgb.tobytes() for p in files[:2]] == [r.tobytes() for r in ref]


def test_variant_scope_restores_also_on_errors(caller_state):
    from mitsuba_scenes.mitsuba import variant_scope

    mi = caller_state
    state = _become_another_caller(mi)
    with pytest.raises(ZeroDivisionError):
        with variant_scope() as inner:
            assert (inner.variant(), inner.log_level()) == ("scalar_rgb", mi.LogLevel.Error)
            1 / 0
    assert (mi.variant(), mi.log_level()) == state


def test_scene_dicts_are_built_for_loading_in_scalar_rgb(motion, caller_state):
    """scene_dict_from leaves the caller's variant; its dict, loaded in a variant_scope, renders render_frame's
    image bit for bit; the caller's scalar_spectral loads it too, but renders other colours (documented)."""
    from mitsuba_scenes.mitsuba import scene_dict_from, variant_scope

    mi = caller_state
    fs = describe(motion, 1, "45", W, H)
    ref = render_frame(fs)
    state = _become_another_caller(mi)
    d = scene_dict_from(fs)
    assert (mi.variant(), mi.log_level()) == state
    with variant_scope() as rgb:
        img = np.array(rgb.render(rgb.load_dict(d)), dtype=np.float32)
    assert img.tobytes() == ref.tobytes()
    mi.set_log_level(mi.LogLevel.Error)
    spectral = np.array(mi.render(mi.load_dict(d)), dtype=np.float32)
    lit = ref.max(axis=-1) > 0
    change = np.abs(spectral - ref).max(axis=-1)[lit] / ref.max(axis=-1)[lit]
    assert spectral.shape == ref.shape and lit.sum() > 100 and np.all(change > 1e-3)


# --- sequence.gif plays in real time -----------------------------------------------------------------------------

def _assert_real_time(path, times, gif_durations):
    """The GIF's frames are the frames at ``times`` (s), each starting within 5 ms of its time; the last lasts
    as long as the one before it, so the total is the span plus one interval, within 10 ms."""
    got = gif_durations(path)
    assert len(got) == len(times) and min(got) >= 20
    starts = np.cumsum([0] + got[:-1]) / 1000.0
    assert np.max(np.abs(starts - (times - times[0]))) <= 0.005 + 1e-9
    span = times[-1] - times[0] + (times[-1] - times[-2])
    assert abs(sum(got) / 1000.0 - span) <= 0.010


def test_gif_of_a_phase_uniform_walk_plays_in_real_time(tmp_path, gif_durations):
    """Frames uniform in gait phase over a speed change: 17-24 ms apart, so every other frame is left out
    (34-48 ms apart) rather than shown for 20 ms."""
    import walker

    path = walker.Path([(0, 0), (1, 0), (3, 0)], speeds=[1.6, 0.8])
    m = walker.walk(walker.HumanModel(), 1.6, 4, path=path, samples_per_step=30)
    dt = np.diff(m.times)
    assert dt.min() < 0.02 and dt.max() > 1.3 * dt.min()  # not uniform in time, denser than 50 per second
    render_sequence(m, tmp_path, "side", 32, 24, workers=1, progress=False)
    _assert_real_time(tmp_path / "sequence.gif", m.times[::2], gif_durations)


def test_gif_of_a_frame_stride_plays_in_real_time(motion, tmp_path, gif_durations):
    frames = range(0, motion.n_frames, 4)
    render_sequence(motion, tmp_path, "45", 32, 24, frames=frames, workers=1, progress=False)
    _assert_real_time(tmp_path / "sequence.gif", motion.times[list(frames)], gif_durations)


def test_gif_of_a_long_sequence_keeps_every_kth_frame_in_real_time(motion, tmp_path, monkeypatch, gif_durations):
    monkeypatch.setattr(render_mod, "GIF_MAX_FRAMES", 7)
    render_sequence(motion, tmp_path, "45", 32, 24, workers=1, progress=False)  # 26 frames: every 4th
    _assert_real_time(tmp_path / "sequence.gif", motion.times[::4], gif_durations)


def test_gif_timing_of_a_long_walk_with_the_real_limit():
    import walker

    m = walker.walk(walker.HumanModel(), 1.3, 12, start="standing", stop="standing")  # 50 samples per step
    idx = list(range(m.n_frames))
    step, durations = render_mod._gif_timing(m, idx, None)
    assert m.n_frames > 2 * render_mod.GIF_MAX_FRAMES and len(durations) <= render_mod.GIF_MAX_FRAMES
    assert step == -(-m.n_frames // render_mod.GIF_MAX_FRAMES) and min(durations) >= 20
    assert sum(durations[:-1]) == pytest.approx(1000 * (m.times[idx[::step][-1]] - m.times[0]))


def test_gif_fps_overrides_and_frames_out_of_order(motion, tmp_path, gif_durations):
    render_sequence(motion, tmp_path / "a", "45", 16, 12, frames=[0, 1, 2, 3], workers=1, progress=False,
                    gif_fps=30)
    got = gif_durations(tmp_path / "a" / "sequence.gif")
    assert len(got) == 4 and set(got) <= {30, 40} and abs(sum(got) - 4000 / 30) <= 5
    step, durations = render_mod._gif_timing(motion, [3, 0, 1], None)  # no time order: the median interval
    dt = 1000 * float(np.median(np.diff(motion.times)))
    assert step == 1 and durations == pytest.approx([dt] * 3)


# --- a script calling render_sequence(workers=2) without the __main__ guard ---------------------------------------
_SCRIPT = """import walker
from mitsuba_scenes import render_sequence

motion = walker.walk(walker.HumanModel(), 1.3, 1, samples_per_step=2)
{first}{guard}render_sequence(motion, "out", "45", 32, 24, frames=[0, 1], workers=2)
"""

#: A render in this process before the pooled one: the spawn workers must not redo it either.
_FIRST = 'render_sequence(motion, "first", "45", 16, 12, frames=[0], workers=1, preview=False, progress=False)\n'


def _run_script(folder: Path, guard: bool, first: bool = False):
    import os
    import subprocess
    import sys

    (folder / "script.py").write_text(_SCRIPT.format(guard='if __name__ == "__main__":\n    ' if guard else "",
                                                     first=_FIRST if first else ""))
    root = str(Path(__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")]))}
    return subprocess.run([sys.executable, "script.py"], cwd=folder, env=env, capture_output=True, text=True,
                          timeout=60)


@pytest.mark.parametrize("first", [False, True], ids=["pool-only", "after-a-serial-render"])
def test_a_script_without_the_main_guard_gets_one_clear_error(tmp_path, first):
    run = _run_script(tmp_path, guard=False, first=first)
    err = run.stderr
    assert "FileExistsError" not in err  # no worker re-ran the first render
    assert run.returncode != 0
    assert "MainGuardError" in err and 'if __name__ == "__main__":' in err and "workers=1" in err, err
    assert "script.py" in err and "BrokenProcessPool" in err  # raised from the pool's error
    assert "bootstrapping phase" not in err and err.count("Traceback") <= 2 and len(err.splitlines()) < 40, err
    left = [p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*") if p.is_file()]
    assert sorted(left) == sorted(["script.py", *(["first/frame_0000.exr", f"first/{MANIFEST_NAME}"] if first else [])])


def test_the_same_script_with_the_main_guard_renders(tmp_path):
    run = _run_script(tmp_path, guard=True)
    assert run.returncode == 0, run.stderr
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted(
        ["frame_0000.exr", "frame_0001.exr", *PREVIEW_NAMES.values(), MANIFEST_NAME])


# ---- EXR for compositors: RGBA, half floats, far depth, standard attributes --------------------------------

def _channel_types(path):
    import OpenEXR

    with OpenEXR.File(str(path), separate_channels=True) as f:
        return {name: c.pixels.dtype for name, c in f.channels().items()}


@pytest.mark.parametrize("view, floor", [("side", False), ("45", True)])
def test_alpha_is_the_figure_and_floor_coverage(motion, tmp_path, view, floor):
    files = render_sequence(motion, tmp_path, view, W, H, frames=[1], workers=1, half=False, floor=floor, segment_ids=True,
                            preview=False, progress=False)
    im = read_exr(files[0])
    fs = describe(motion, 1, view, W, H, floor=floor)
    _, ref_ids = reference.hits(fs)
    assert im.alpha.dtype == np.float32 and set(np.unique(im.alpha)) <= {0.0, 1.0}
    assert np.array_equal(im.alpha == 1, ref_ids >= 0)  # figure and floor: 1; background: 0
    assert np.array_equal(im.alpha == 1, im.segment_id > 0)
    assert np.all(im.rgb[im.alpha == 0] == 0)  # premultiplied: no radiance outside the coverage
    if not floor:
        assert 0.02 < im.alpha.mean() < 0.5  # the figure alone
    assert im.rgb.tobytes() == render_frame(fs).tobytes()  # radiance unchanged by the RGBA film


def test_half_frames_keep_depth_ids_and_cryptomatte_at_full_precision(motion, tmp_path):
    files = render_sequence(motion, tmp_path, "side", W, H, frames=[1], workers=1, half=True, depth=True,
                            segment_ids=True, cryptomatte=True, preview=False, progress=False)
    types = _channel_types(files[0])
    assert {types[c] for c in "RGBA"} == {np.dtype(np.float16)}
    assert types["depth.Z"] == np.float32 and types["IndexOB.X"] == np.uint32
    assert {types[f"CryptoObject00.{c}"] for c in "RGBA"} == {np.dtype(np.float32)}
    im = read_exr(files[0])
    rgb = render_frame(describe(motion, 1, "side", W, H))
    assert np.array_equal(im.rgb, rgb.astype(np.float16).astype(np.float32))


def test_far_depth_is_written_where_nothing_is_hit(motion, tmp_path):
    kwargs = dict(frames=[1], workers=1, depth=True, floor=False, preview=False, progress=False)
    inf = read_exr(render_sequence(motion, tmp_path / "a", "side", W, H, **kwargs)[0])
    far = read_exr(render_sequence(motion, tmp_path / "b", "side", W, H, far_depth=1e10, **kwargs)[0])
    miss = np.isinf(inf.depth)
    assert miss.mean() > 0.5 and np.all(far.depth[miss] == np.float32(1e10))
    assert np.array_equal(far.depth[~miss], inf.depth[~miss])


def test_standard_attributes_describe_the_camera_and_the_sequence(motion, tmp_path):
    from fractions import Fraction

    from mitsuba_scenes.exr import frames_per_second

    files = render_sequence(motion, tmp_path, "45", W, H, frames=[0, 2], workers=1, segment_ids=True,
                            owner="Jane Doe", preview=False, progress=False)
    for f, path in zip((0, 2), files):
        im = read_exr(path)
        a = im.attributes
        fs = describe(motion, f, "45", W, H)
        to_cam, to_ndc = a["worldToCamera"].astype(np.float64), a["worldToNDC"].astype(np.float64)
        assert a["worldToCamera"].dtype == np.float32 and a["worldToNDC"].shape == (4, 4)
        np.testing.assert_allclose(np.r_[fs.camera.eye, 1.0] @ to_cam, [0, 0, 0, 1], atol=1e-5)
        head = np.r_[fs.centers[0], 1.0]
        np.testing.assert_allclose((head @ to_cam)[2], fs.camera.project(fs.centers[0])[1], rtol=1e-6)
        q = head @ to_ndc
        i, j = int(q[0] / q[3] * W), int(q[1] / q[3] * H)
        assert im.segment_id[j, i] == 1  # the head's centre projects onto a head pixel
        assert a["framesPerSecond"] == frames_per_second(motion.times) and isinstance(a["framesPerSecond"], Fraction)
        assert abs(float(a["framesPerSecond"]) - 1 / np.median(np.diff(motion.times))) < 1e-4
        assert a["owner"] == "Jane Doe" and f"frame {f} of {motion.n_frames}" in a["comments"]
    no_owner = render_sequence(motion, tmp_path / "b", "45", W, H, frames=[0], workers=1, preview=False,
                               progress=False)
    assert "owner" not in read_exr(no_owner[0]).attributes


def test_blender_layout_through_render_sequence(motion, tmp_path):
    files = render_sequence(motion, tmp_path, "side", W, H, frames=[1], workers=1, half=False, depth=True, segment_ids=True,
                            cryptomatte=True, layout="blender", preview=False, progress=False)
    assert {"ViewLayer.Combined.A", "ViewLayer.Depth.Z", "ViewLayer.IndexOB.X",
            "ViewLayer.CryptoObject00.R"} <= set(_channel_types(files[0]))
    im = read_exr(files[0])
    assert im.rgb.tobytes() == render_frame(describe(motion, 1, "side", W, H)).tobytes()
    assert np.array_equal(im.cryptomatte.matte("head") > 0, im.segment_id == 1)


@pytest.mark.parametrize("kwargs, match", [
    ({"half": "yes"}, "half must be True or False"),
    ({"cryptomatte": 1}, "cryptomatte must be True or False"),
    ({"far_depth": -1.0}, r"far_depth must be in \(0, "),
    ({"far_depth": float("nan")}, r"far_depth must be in \(0, "),
    ({"layout": "nuke"}, "layout must be one of 'standard', 'blender'"),
    ({"owner": 7}, "owner must be a non-empty string or None"),
])
def test_bad_exr_options_are_refused_before_anything_is_written(motion, tmp_path, no_render, kwargs, match):
    out = tmp_path / "out"
    with pytest.raises(ValueError, match=match):
        render_sequence(motion, out, "45", W, H, frames=[0], progress=False, **kwargs)
    assert not out.exists()


def test_png_frames_beside_or_instead_of_exr(motion, tmp_path):
    """png=True writes an 8-bit sRGB RGBA PNG per frame: colour = to_srgb8 of the EXR's radiance, alpha 255 on
    the figure and floor, 0 elsewhere; exr=False leaves the EXRs out."""
    from PIL import Image

    from mitsuba_scenes.preview import to_srgb8

    both = render_sequence(motion, tmp_path / "both", "side", W, H, frames=[0, 3], workers=1, progress=False,
                           preview=False, png=True, half=False)
    assert _names(both) == ["frame_0000.exr", "frame_0000.png", "frame_0003.exr", "frame_0003.png"]
    im = read_exr(both[2])
    with Image.open(both[3]) as png:
        assert png.mode == "RGBA" and png.size == (W, H)
        px = np.asarray(png)
    np.testing.assert_array_equal(px[..., :3], to_srgb8(im.rgb))
    np.testing.assert_array_equal(px[..., 3], np.where(im.alpha > 0, 255, 0))
    assert 0 < (px[..., 3] == 0).sum() < px[..., 3].size  # the side view shows some sky
    only = render_sequence(motion, tmp_path / "png", "side", W, H, frames=[3], workers=1, progress=False,
                           png=True, exr=False)
    assert _names(only) == ["frame_0003.png", *PREVIEW_NAMES.values()]
    with Image.open(only[0]) as png:
        np.testing.assert_array_equal(np.asarray(png), px)
    with pytest.raises(ValueError, match="exr and png must not both be False"):
        render_sequence(motion, tmp_path / "none", exr=False)
    with pytest.raises(ValueError, match="half, cryptomatte, depth and segment_ids apply to EXR frames"):
        render_sequence(motion, tmp_path / "none", exr=False, png=True, half=True)
    assert not (tmp_path / "none").exists()


def test_progress_bar_shows_the_expected_size(motion, tmp_path, capsys):
    from mitsuba_scenes.exr import expected_frame_bytes

    render_sequence(motion, tmp_path / "f", "45", W, H, frames=[0, 1], workers=1, preview=False, half=True)
    err = capsys.readouterr().err
    size = 2 * expected_frame_bytes(W, H, half=True)
    assert f"(EXR up to ~{size / 1e6:.1f} MB)" in err


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o027, 0o640)])
def test_every_output_honours_the_umask(motion, tmp_path, umask, mode):
    """EXR, PNG and GIF outputs get 0666 less the umask, like any file the user creates (not mkstemp's 0600),
    in this process and from pool workers (spawned under the same umask)."""
    old = os.umask(umask)
    try:
        files = render_sequence(motion, tmp_path / "f", "45", W, H, frames=[0, 1], workers=1, progress=False,
                                png=True)
        pooled = render_sequence(motion, tmp_path / "g", "45", W, H, frames=[0, 1], workers=2, progress=False,
                                 preview=False)
    finally:
        os.umask(old)
    assert {p.suffix for p in files} == {".exr", ".png", ".gif"}
    assert {p.name: oct(p.stat().st_mode & 0o777) for p in files + pooled} == \
        {p.name: oct(mode) for p in files + pooled}


def test_a_failed_png_takes_its_frames_exr_with_it(motion, tmp_path, monkeypatch):
    """A frame is its EXR and its PNG: when the PNG of the third frame fails, its EXR goes too; the two frames
    finished stay whole, for a resume."""
    calls = []
    real = render_mod.worker.write_png

    def failing(path, *args, **kwargs):
        calls.append(path)
        if len(calls) == 3:
            raise OSError(28, "No space left on device", str(path))
        return real(path, *args, **kwargs)

    monkeypatch.setattr(render_mod.worker, "write_png", failing)
    out = tmp_path / "f"
    with pytest.raises(OSError, match="No space left"):
        render_sequence(motion, out, "45", 16, 12, frames=[0, 1, 2, 3], workers=1, progress=False, preview=False,
                        png=True)
    assert len(calls) == 3
    assert sorted(p.name for p in out.iterdir()) == ["frame_0000.exr", "frame_0000.png", "frame_0001.exr",
                                                     "frame_0001.png", MANIFEST_NAME]


# --- workers capped to the cores and the memory (mitsuba_scenes._spawn.fitting_workers) ------------------------


def test_more_workers_than_cores_are_capped_with_a_warning(motion, tmp_path, monkeypatch):
    """workers above the core count start no more processes than there are cores: a RuntimeWarning, pointing
    at the call, says so (more only share the cores, each paying its start and its memory)."""
    monkeypatch.setattr(render_mod.os, "cpu_count", lambda: 1)
    with pytest.warns(RuntimeWarning, match="rendering with 1 worker, not workers=3: this machine has 1 core") as w:
        files = render_sequence(motion, tmp_path, "45", W, H, frames=[0, 1], workers=3, preview=False,
                                progress=False)
    assert [x.filename for x in w] == [__file__]
    assert _names(files)[:2] == _exr_names(motion.n_frames, [0, 1])


def test_default_workers_fit_into_the_memory(monkeypatch):
    from mitsuba_scenes import _spawn

    monkeypatch.setattr(render_mod.os, "cpu_count", lambda: 4)
    monkeypatch.setattr(_spawn, "available_memory", lambda: 1e9)  # 3840x2160 with depth and ids: ~1.1 GB each
    assert default_workers(100, 3840, 2160) == 1
    monkeypatch.setattr(_spawn, "available_memory", lambda: 8e9)
    assert default_workers(100, 3840, 2160) == 4


def test_frames_are_described_as_they_render_not_all_up_front(tmp_path, monkeypatch):
    """Setup is O(1) in the number of frames: when the first frame starts rendering only a few of the 2,001
    have been described (the first and last of each shot, checked up front, and the first to render)."""
    import walker
    from mitsuba_scenes import frame_jobs

    long_walk = walker.walk(walker.HumanModel(), 1.3, 80, samples_per_step=25)
    calls = []
    real = frame_jobs.describe
    monkeypatch.setattr(frame_jobs, "describe", lambda *a, **k: (calls.append(a[1]), real(*a, **k))[1])

    def first_frame(job):
        raise RuntimeError(f"stop: {len(calls)} described")

    monkeypatch.setattr(render_mod.worker, "render_job", first_frame)
    with pytest.raises(RuntimeError, match=r"stop: (\d+) described") as info:
        render_sequence(long_walk, tmp_path / "f", "45", 16, 12, workers=1, progress=False)
    assert long_walk.n_frames == 2001 and int(info.value.args[0].split()[1]) <= 4


def test_the_pool_queue_stays_short(motion, tmp_path, monkeypatch):
    """The pool is fed as frames finish: never more than POOL_QUEUE_PER_WORKER jobs a worker in flight, so the
    scenes of a long job are never all in memory (checked with a stand-in executor that runs each job at once)."""
    from concurrent.futures import Future

    in_flight, peak = set(), []

    class Executor:
        def __init__(self, max_workers, **kw):
            self.workers = max_workers

        def submit(self, fn, *args):
            fut = Future()
            fut.set_result(render_mod._Result(None, None, None, {}) if fn is render_mod.worker.render_job else None)
            in_flight.add(fut)
            peak.append(len(in_flight))
            return fut

        def shutdown(self, **kw):
            pass

    real_wait = render_mod.wait

    def wait(fs, **kw):
        done, rest = real_wait(fs, **kw)
        in_flight.difference_update(done)
        return done, rest

    monkeypatch.setattr(render_mod, "ProcessPoolExecutor", Executor)
    monkeypatch.setattr(render_mod, "wait", wait)
    monkeypatch.setattr(render_mod._spawn, "capped_workers", lambda n, *a: n)
    jobs = render_mod.FrameJobs(motion, list(range(20)), [("45", {}, None)] * 20,
                                [(tmp_path / f"{k}.exr", True, None) for k in range(20)], 16, 12, True, {}, 1,
                                depth=False, segment_ids=False, overwrite=False, compression="zip", preview=False)
    results = [None] * 20
    render_mod._run_pool(jobs, None, 2, results, None)
    assert len(peak) == 20 and all(r is not None for r in results)
    assert max(peak) == 2 * render_mod.POOL_QUEUE_PER_WORKER


@pytest.mark.parametrize("kw, match", [
    ({"far_depth": 1e10}, "far_depth sets the depth channel's background: it needs depth=True"),
    ({"exr": False, "png": True, "owner": "Ada"}, "owner apply to EXR frames"),
    ({"exr": False, "png": True, "layout": "blender"}, "layout apply to EXR frames"),
    ({"exr": False, "png": True, "compression": "zstd"}, "compression apply to EXR frames"),
    ({"owner": ""}, "owner must be a non-empty string or None"),
    ({"gif_fps": 80}, r"gif_fps must be in \(0, 50\]"),
    ({"overwrite": "False"}, "overwrite must be True or False"),
])
def test_options_that_would_be_ignored_are_refused_as_on_the_command_line(motion, tmp_path, kw, match):
    with pytest.raises(ValueError, match=match):
        render_sequence(motion, tmp_path / "f", "45", 16, 12, frames=[0], workers=1, progress=False, **kw)
    assert not (tmp_path / "f").exists()


def test_a_bad_option_in_a_later_shot_is_refused_before_the_first_frame(motion, tmp_path, monkeypatch):
    """A shot's camera options are checked when it is made; and whatever a later shot's frames would fail on
    is found before the first frame renders (FrameJobs describes the first and last frame of each shot)."""
    with pytest.raises(ValueError, match="fov_deg must be in"):
        ViewShot("45", frames=1, options={"fov_deg": 500})
    from mitsuba_scenes import cameras

    monkeypatch.setattr(cameras, "check_options", lambda options: None)  # as if the shot had not been checked
    import mitsuba_scenes.sweeps as sweeps_module

    monkeypatch.setattr(sweeps_module, "check_options", lambda options: None)
    sweep = Sweep((ViewShot("45", frames=1, options={"fov_deg": 40}), ViewShot("45", frames=1,
                                                                             options={"fov_deg": 500})))
    with pytest.raises(ValueError, match="fov_deg must be in"):
        render_sequence(motion, tmp_path / "f", sweep, 16, 12, workers=1, progress=False, preview=False)
    assert not (tmp_path / "f").exists()


def test_a_frame_beyond_the_coordinate_bound_is_refused_before_the_first_frame(motion, tmp_path):
    centers = motion.centers.copy()
    centers[5:, :, 0] += 2e7
    far = dataclasses.replace(motion, centers=centers)
    with pytest.raises(ValueError, match="motion frame 5 lies 2e\\+07 m from the origin"):
        render_sequence(far, tmp_path / "f", "45", 16, 12, workers=1, progress=False)
    assert not (tmp_path / "f").exists()


def test_half_floats_by_default_and_the_pngs_and_previews_show_what_the_exr_holds(motion, tmp_path):
    """The default frame is half-float colour; its PNG and the GIF thumbnails are made from those values, so a
    resumed job (whose previews come from the stored frames) writes the same previews."""
    from mitsuba_scenes.preview import to_srgb8

    files = render_sequence(motion, tmp_path / "a", "45", W, H, frames=[0, 1, 2], workers=1, progress=False,
                            png=True)
    im = read_exr(files[0])
    raw = render_frame(describe(motion, 0, "45", W, H))
    assert im.rgb.tobytes() == raw.astype(np.float16).astype(np.float32).tobytes()
    assert im.rgb.tobytes() != raw.tobytes()  # half, not float32
    with Image.open(files[1]) as png:
        np.testing.assert_array_equal(np.asarray(png)[..., :3], to_srgb8(im.rgb))
    gif = (tmp_path / "a" / PREVIEW_NAMES["gif"]).read_bytes()
    (tmp_path / "a" / frame_filename(1, motion.n_frames)).unlink()  # resume: frames 0 and 2 kept
    again = render_sequence(motion, tmp_path / "a", "45", W, H, frames=[0, 1, 2], workers=1, progress=False,
                            png=True)
    assert len(again.kept) >= 2 and (tmp_path / "a" / PREVIEW_NAMES["gif"]).read_bytes() == gif


def test_the_pool_is_kept_warm_for_the_next_render_and_dropped_after_a_failure(motion, tmp_path, monkeypatch):
    from mitsuba_scenes import _pool

    _pool.close_pool()
    render_sequence(motion, tmp_path / "a", "45", W, H, frames=[0, 1, 2], workers=2, progress=False, preview=False)
    kept = _pool._kept
    assert kept is not None and kept[2][0] == 2
    pids = set(kept[0]._processes)
    render_sequence(motion, tmp_path / "b", "45", W, H, frames=[0, 1, 2], workers=2, progress=False, preview=False)
    assert _pool._kept[0] is kept[0] and set(kept[0]._processes) == pids  # the same workers rendered it
    monkeypatch.setenv("WALKER_EXR_ZIP_LEVEL", "6")  # workers keep the environment they started with
    render_sequence(motion, tmp_path / "env", "45", W, H, frames=[0, 1, 2], workers=2, progress=False, preview=False)
    assert _pool._kept[0] is not kept[0]
    monkeypatch.delenv("WALKER_EXR_ZIP_LEVEL")
    kept = _pool._kept
    render_sequence(motion, tmp_path / "b2", "45", W, H, frames=[0, 1, 2], workers=2, progress=False, preview=False)
    assert _pool._kept[0] is not kept[0]  # and back: the environment differs again
    kept, pids = _pool._kept, set(_pool._kept[0]._processes)
    procs = list(kept[0]._processes.values())
    os.kill(procs[0].pid, 9)  # a worker killed from outside: the pool is not used again
    procs[0].join(10)
    render_sequence(motion, tmp_path / "c", "45", W, H, frames=[0, 1, 2], workers=2, progress=False, preview=False)
    assert _pool._kept[0] is not kept[0] and not set(_pool._kept[0]._processes) & pids
    fresh = list(_pool._kept[0]._processes.values())
    fs = describe(motion, 0, "45", 16, 12)
    ok = render_mod._Job(fs, str(tmp_path / "ok.exr"), {}, False, False, False, None, "zip", False)
    jobs = [ok, dataclasses.replace(ok, path=str(tmp_path / "missing" / "b.exr"))]
    with pytest.raises(FileNotFoundError):  # a frame that fails in a worker: that pool is shut down, not kept
        render_mod._run_pool(jobs, None, 2, [None, None], None)
    assert _pool._kept is None and not any(p.is_alive() for p in fresh)
    render_sequence(motion, tmp_path / "e", "45", W, H, frames=[0, 1], workers=2, progress=False, preview=False)
    procs = list(_pool._kept[0]._processes.values())
    _pool.close_pool()
    assert _pool._kept is None and not any(p.is_alive() for p in procs)
