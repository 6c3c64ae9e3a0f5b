"""The ``walker`` command line (mitsuba_scenes.cli.main): success paths, --help, one-line errors with exit code 2."""

from __future__ import annotations

import os

import numpy as np
import pytest

from mitsuba_scenes.cli import main, parse_size
from mitsuba_scenes.exr import read_exr

TINY = ["--size", "48x36", "--steps", "1", "--samples-per-step", "25", "--workers", "1", "--no-progress"]


def _one_error_line(capsys, *needles):
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("walker: error: ")
    for n in needles:
        assert n in lines[0], lines[0]
    return lines[0]


def test_bare_walker_prints_the_overview_and_version(capsys):
    """`walker` alone shows the help (exit 0), `walker --version` the versions of walker and its renderer."""
    assert main([]) == 0
    out = capsys.readouterr().out
    assert "usage: walker" in out and "render" in out and "export" in out
    assert main(["--version"]) == 0
    out = capsys.readouterr().out
    from importlib import metadata

    assert out.startswith(f"walker {metadata.version('walker')} (mitsuba {metadata.version('mitsuba')}")


def test_python_dash_m_walker_runs_the_command_line():
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "walker", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.startswith("walker "), r.stderr
    r = subprocess.run([sys.executable, "-m", "walker", "render", "--size", "bad"], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.startswith("walker: error: --size"), r.stderr


@pytest.mark.parametrize("argv", [["--help"], ["render", "--help"], ["sweep", "--help"], ["plot", "--help"],
                                  ["export", "--help"]])
def test_help_exits_zero(argv, capsys):
    assert main(argv) == 0
    assert "usage: walker" in capsys.readouterr().out


@pytest.mark.render
def test_render_writes_frames_previews_and_a_summary(tmp_path, capsys):
    out = tmp_path / "frames"
    assert main(["render", *TINY, "--view", "side", "--out", str(out), "--depth"]) == 0
    stdout = capsys.readouterr().out
    exrs = sorted(p.name for p in out.glob("*.exr"))
    assert exrs and exrs[0] == "frame_0000.exr"
    assert {"preview.png", "sequence.gif", "strobe.png"} <= {p.name for p in out.iterdir()}
    assert f"wrote {len(exrs)} EXR frame(s)" in stdout and "strobe.png" in stdout
    im = read_exr(out / exrs[-1])
    assert im.rgb.shape == (36, 48, 3) and im.depth is not None and im.attributes["view"] == "side"


@pytest.mark.render
def test_existing_output_without_overwrite_is_refused(tmp_path, capsys):
    """The same command again resumes (here nothing is left to do: no file is touched); another job into the
    folder is refused with one line naming the difference, and replaces the old job with --overwrite."""
    out = tmp_path / "frames"
    assert main(["render", *TINY, "--no-preview", "--out", str(out)]) == 0
    capsys.readouterr()
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    assert main(["render", *TINY, "--no-preview", "--out", str(out)]) == 0
    n = len(before) - 1  # the frames, without the manifest
    stdout = capsys.readouterr().out
    assert f"wrote {n} EXR frame(s)" in stdout and f"({n} kept from an earlier run)" in stdout
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before
    assert main(["render", *TINY, "--no-preview", "--view", "side", "--out", str(out)]) == 2
    _one_error_line(capsys, "another job", "view 45 there, side here", "--overwrite")
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before
    assert main(["render", *TINY, "--no-preview", "--view", "side", "--out", str(out), "--overwrite"]) == 0
    assert read_exr(out / "frame_0000.exr").attributes["view"] == "side"


@pytest.mark.render
def test_sweep_command_renders_the_shots(tmp_path):
    toml = tmp_path / "shots.toml"
    toml.write_text('[[shots]]\nkind = "view"\nview = "front"\nframes = 2\n'
                    '[[shots]]\nkind = "orbit"\nazimuth_from_deg = 0\nazimuth_to_deg = 90\nframes = 3\n')
    out = tmp_path / "sweep"
    assert main(["sweep", str(toml), *TINY, "--no-preview", "--out", str(out)]) == 0
    views = [read_exr(p).attributes["view"] for p in sorted(out.glob("*.exr"))]
    assert views == ["front", "front", "orbit", "orbit", "orbit"]


@pytest.mark.parametrize("argv, needles", [
    (["render", "--view", "top"], ["--view must be one of 45, side, front", "'top'"]),
    (["render", "--size", "640x"], ["--size must be WIDTHxHEIGHT", "'640x'"]),
    (["render", "--size", "0x480"], ["--size must have width and height in [1, 16384]"]),
    (["render", "--workers", "0"], ["--workers must be an integer in [1, 64]"]),
    (["render", "--steps", "0"], ["--steps must be an integer >= 1"]),
    (["render", "--compression", "jpeg"], ["--compression must be one of"]),
    (["render", "--speed", "fast"], ["--speed", "invalid float value"]),
    (["render", "--frobnicate"], ["unrecognized arguments: --frobnicate"]),
    (["dance"], ["invalid choice: 'dance'"]),
    (["export"], ["--bvh"]),
    (["render", "--fps", "0.5"], ["--fps must be in [1, 1000] frames per second"]),
    (["render", "--fps", "30", "--samples-per-step", "10"], ["give --fps", "or --samples-per-step", "not both"]),
    (["render", "--waypoints", "0,0 4"], ["--waypoints must be"]),
    (["render", "--waypoints", "0,0"], ["--waypoints must be at least two finite points"]),
    (["render", "--waypoints", "0,0 4,0 6,3", "--speeds", "1.3,1,1"], ["--speeds must give one speed or one per "
                                                                      "segment (2"]),
    (["render", "--waypoints", "0,0 4,0", "--speeds", "9"], ["--speeds: path speeds must be in ["]),
    (["render", "--speeds", "1.3"], ["--speeds needs --waypoints"]),
    (["render", "--frames", "1:2:0"], ["--frames must be START:STOP:STEP"]),
    (["render", "--frames", "a:b"], ["--frames must be START:STOP:STEP"]),
    (["render", "--frames", "5000:"], ["--frames '5000:' selects no frame of the walk's"]),
    (["render", "--motion", "missing.npz"], ["--motion 'missing.npz': no such file"]),
    (["render", "--layout", "nuke"], ["--layout must be one of standard, blender", "'nuke'"]),
    (["render", "--workers", "65"], ["--workers must be an integer in [1, 64]"]),
    (["render", "--compression", "lzma"], ["--compression must be one of"]),
    (["render", "--far-depth", "1e10"], ["--far-depth", "needs --depth"]),
    (["render", "--owner", " "], ["--owner must name someone"]),
    (["render", "--png", "--no-exr", "--layout", "blender"], ["--layout only apply to EXR frames"]),
    (["export", "--bvh", "w.bvh", "--camera", "side"], ["--camera is the camera of the USD file: it needs --usd"]),
    (["render", "--motion", "."], ["--motion '.' is a folder"]),
    (["render", "--depth", "--far-depth", "-1"], ["--far-depth must be a finite depth > 0 in metres"]),
    (["render", "--depth", "--far-depth", "inf"], ["--far-depth must be a finite depth > 0 in metres"]),
    (["render", "--no-exr"], ["--no-exr needs --png"]),
    (["render", "--png", "--no-exr", "--half", "--depth"], ["--half, --depth only apply to EXR frames"]),
    (["export", "--bvh", "w.bvh", "--motion", "w.npz", "--speed", "1.1"], ["--motion renders a saved walk",
                                                                          "leave out --speed"]),
])
def test_bad_input_gives_one_line_and_exit_2(argv, needles, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    _one_error_line(capsys, *needles)
    assert list(tmp_path.iterdir()) == []  # nothing written (the default --out is not even created)


def test_out_that_is_a_file(tmp_path, capsys):
    f = tmp_path / "frames"
    f.write_text("x")
    assert main(["render", "--out", str(f)]) == 2
    _one_error_line(capsys, "exists and is not a folder")


def _deny_writes_under(monkeypatch, folder):
    """Root ignores permission bits (CI runs as root): make os.access refuse writes below ``folder`` too."""
    real = os.access

    def access(path, mode, *args, **kwargs):
        if mode & os.W_OK and os.path.abspath(path).startswith(str(folder)):
            return False
        return real(path, mode, *args, **kwargs)

    monkeypatch.setattr(os, "access", access)


def test_unwritable_out(tmp_path, capsys, monkeypatch):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    _deny_writes_under(monkeypatch, ro)
    try:
        assert main(["render", "--out", str(ro / "frames")]) == 2
        _one_error_line(capsys, "is not writable")
    finally:
        ro.chmod(0o700)


def test_missing_and_bad_sweep_files(tmp_path, capsys):
    assert main(["sweep", str(tmp_path / "none.toml"), "--out", str(tmp_path / "o")]) == 2
    _one_error_line(capsys, "no sweep file", "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text('[[shots]]\nkind = "zoom"\n')
    assert main(["sweep", str(bad), "--out", str(tmp_path / "o")]) == 2
    _one_error_line(capsys, "shots[0].kind must be one of 'view', 'orbit'")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_export_bvh_and_refusal_to_overwrite(tmp_path, capsys):
    out = tmp_path / "walk.bvh"
    assert main(["export", "--bvh", str(out), "--steps", "1", "--samples-per-step", "25"]) == 0
    text = out.read_text()
    assert text.startswith("HIERARCHY") and "MOTION" in text
    assert "wrote" in capsys.readouterr().out
    assert main(["export", "--bvh", str(out)]) == 2
    _one_error_line(capsys, "--bvh", "already exists", "--overwrite")
    assert out.read_text() == text


def test_plot_writes_a_png(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "profiles.png"
    assert main(["plot", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["plot", "--out", str(out)]) == 2
    _one_error_line(capsys, "--out", "already exists")


def test_plot_without_matplotlib_says_how_to_install(tmp_path, capsys, monkeypatch):
    import walker.plot

    def missing(*args, **kwargs):
        raise ImportError("No module named 'matplotlib'")

    monkeypatch.setattr(walker.plot, "plot_joint_profiles", missing)
    assert main(["plot", "--out", str(tmp_path / "p.png"), "--steps", "2", "--samples-per-step", "25"]) == 2
    _one_error_line(capsys, "matplotlib", 'pip install "walker[plot]"')
    assert list(tmp_path.iterdir()) == []


def test_parse_size():
    assert parse_size("640x480") == (640, 480) and parse_size("32X24") == (32, 24)
    for bad in ("640", "x480", "axb", "640x480x3", "-1x5"):
        with pytest.raises(ValueError, match="--size"):
            parse_size(bad)


def test_quick_start_defaults():
    """`walker render --out frames/` alone: a short walk (4 steps at 1.3 m/s, 1.75 m, 30 frames per second) at
    640x480, view 45, previews."""
    from mitsuba_scenes.cli import build_parser
    from mitsuba_scenes.cli_walk import make_motion

    a = build_parser().parse_args(["render", "--out", "frames/"])
    assert (a.size, a.view) == ("640x480", "45")
    assert not (a.no_preview or a.depth or a.segment_ids or a.overwrite or a.fixed or a.quiet or a.no_progress)
    assert a.workers is None and a.compression == "zip"
    m = make_motion(a)
    assert (m.meta["steps"], m.meta["speed_m_s"], m.meta["height_m"], m.meta["fps"]) == (4, 1.3, 1.75, 30.0)
    plot = make_motion(build_parser().parse_args(["plot"]))
    assert plot.meta["samples_per_step"] == 25 and plot.meta["fps"] is None


def test_cli_and_helpers_do_not_import_mitsuba():
    import subprocess
    import sys

    code = ("import sys; import mitsuba_scenes.cli as c, mitsuba_scenes.sweeps, mitsuba_scenes.exr, "
            "mitsuba_scenes.preview, mitsuba_scenes.render; "
            "rc = c.main(['render', '--help']); assert rc == 0; "
            "bad = [m for m in ('mitsuba', 'drjit') if m in sys.modules]; assert not bad, bad")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    assert r.returncode == 0, r.stderr


def test_empty_output_names_are_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # an empty --out must not mean "the current folder"
    for argv, flag in ((["render", *TINY, "--out", ""], "--out"), (["export", "--bvh", ""], "--bvh"),
                       (["plot", "--out", " "], "--out")):
        assert main(argv) == 2
        _one_error_line(capsys, flag, "empty")
    assert list(tmp_path.iterdir()) == []


def test_size_with_too_many_pixels_is_refused(tmp_path, capsys):
    assert main(["render", "--size", "16384x16384", "--out", str(tmp_path / "o")]) == 2
    _one_error_line(capsys, "--size", "33,554,432")
    assert not (tmp_path / "o").exists()


def test_plot_over_a_cycle_needs_two_steps(tmp_path, capsys):
    assert main(["plot", "--steps", "1", "--out", str(tmp_path / "p.png")]) == 2
    _one_error_line(capsys, "--steps", ">= 2")


def test_os_errors_while_writing_name_the_flag_and_the_users_path(tmp_path, capsys, monkeypatch):
    """A full disk (or a special file system) reports the user's path, not our temporary file's."""
    import errno

    import mitsuba_scenes.render as render_mod

    def no_space(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "o" / ".frame_0000.exr.x.tmp"))

    monkeypatch.setattr(render_mod, "render_sequence", no_space)
    assert main(["render", *TINY, "--out", str(tmp_path / "o")]) == 2
    line = _one_error_line(capsys, "--out", repr(str(tmp_path / "o")), "No space left on device")
    assert ".tmp" not in line


def test_a_dead_worker_is_one_line_not_a_traceback(tmp_path, capsys, monkeypatch):
    from concurrent.futures.process import BrokenProcessPool

    import mitsuba_scenes.render as render_mod

    def dies(*args, **kwargs):
        raise BrokenProcessPool("A process in the process pool was terminated abruptly")

    monkeypatch.setattr(render_mod, "render_sequence", dies)
    assert main(["render", *TINY, "--out", str(tmp_path / "o")]) == 1
    _one_error_line(capsys, "worker", "--size")


def test_export_csv_and_clinical_plot(tmp_path, capsys):
    csv, png = tmp_path / "angles.csv", tmp_path / "clinical.png"
    assert main(["export", "--csv", str(csv), "--steps", "2", "--samples-per-step", "5"]) == 0
    assert "wrote" in capsys.readouterr().out and csv.read_text().startswith("# walker clinical gait angles")
    assert main(["plot", "--clinical", "--out", str(png), "--steps", "4", "--samples-per-step", "8"]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert main(["export", "--steps", "2"]) == 2
    assert "--bvh FILE and/or --csv FILE" in capsys.readouterr().err


def test_walks_from_and_into_standing(tmp_path, capsys):
    """--from-standing (or --start/--stop standing): one extra step and the held standing frames; too few steps
    and unknown ends are one-line usage errors."""
    steady, standing = tmp_path / "steady.csv", tmp_path / "standing.csv"
    assert main(["export", "--csv", str(steady), "--steps", "6", "--samples-per-step", "5"]) == 0
    assert main(["export", "--csv", str(standing), "--steps", "6", "--samples-per-step", "5", "--from-standing"]) == 0
    rows = [sum(1 for line in p.read_text().splitlines() if not line.startswith("#")) - 1 for p in (steady, standing)]
    assert rows[0] == 6 * 5 + 1 and rows[1] > rows[0] + 5
    capsys.readouterr()
    assert main(["export", "--csv", str(tmp_path / "a.csv"), "--steps", "1", "--start", "standing"]) == 2
    _one_error_line(capsys, "--speed/--steps", "steps must be at least")
    assert main(["export", "--csv", str(tmp_path / "b.csv"), "--stop", "sitting"]) == 2
    _one_error_line(capsys, "--stop must be steady or standing")


@pytest.mark.render
def test_render_along_waypoints_a_frame_range_quietly(tmp_path, capsys):
    out = tmp_path / "path"
    argv = ["render", "--waypoints", "0,0 3,0 4.5,1.5", "--speeds", "1.3,1.0", "--steps", "4", "--frames", "0:20:5",
            "--compression", "ZIP",
            "--size", "32x24", "--workers", "1", "--no-preview", "--quiet", "--out", str(out)]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == ""
    names = sorted(p.name for p in out.glob("frame_*"))
    assert names == ["frame_0000.exr", "frame_0005.exr", "frame_0010.exr", "frame_0015.exr"]
    assert sorted(p.name for p in out.iterdir()) == [*names, "walker_job.json"]
    assert [read_exr(out / n).attributes["frame"] for n in names] == [0, 5, 10, 15]


@pytest.mark.render
def test_render_and_export_a_saved_motion(tmp_path, capsys):
    import walker

    m = walker.walk(walker.HumanModel(1.6), 1.1, 2, fps=24.0)
    saved = m.save(tmp_path / "walk.npz")
    assert main(["render", "--motion", str(saved), "--frames", "7", "--size", "32x24", "--workers", "1",
                 "--no-preview", "--no-progress", "--out", str(tmp_path / "f")]) == 0
    im = read_exr(tmp_path / "f" / "frame_0007.exr")
    assert im.attributes["time_s"] == pytest.approx(7 / 24.0, rel=1e-6)
    bvh = tmp_path / "walk.bvh"
    assert main(["export", "--motion", str(saved), "--bvh", str(bvh), "--no-progress"]) == 0
    lines = bvh.read_text().splitlines()
    assert f"Frames: {m.n_frames}" in lines and "Frame Time: 0.041666667" in lines
    assert "wrote" in capsys.readouterr().out


def test_export_plays_at_30_fps_by_default(tmp_path):
    bvh = tmp_path / "w.bvh"
    assert main(["export", "--bvh", str(bvh), "--steps", "2", "--quiet"]) == 0
    assert "Frame Time: 0.033333333" in bvh.read_text().splitlines()


def test_a_sweep_longer_than_the_walk_gets_more_steps_not_denser_frames(capsys):
    from mitsuba_scenes.cli import build_parser
    from mitsuba_scenes.cli_walk import make_motion

    args = build_parser().parse_args(["sweep", "45", "--steps", "1"])
    m = make_motion(args, min_frames=200)
    assert m.n_frames >= 200 and m.meta["fps"] == 30.0 and m.meta["steps"] > 1
    assert f"--steps raised from 1 to {m.meta['steps']}" in capsys.readouterr().err
    short = make_motion(args, min_frames=2)
    assert short.meta["steps"] == 1 and short.meta["fps"] == 30.0
    args = build_parser().parse_args(["sweep", "45", "--steps", "1", "--samples-per-step", "10", "--quiet"])
    m = make_motion(args, min_frames=45)
    assert m.meta["samples_per_step"] == 10 and m.n_frames >= 45
    assert capsys.readouterr().err == ""  # --quiet: errors only


def test_plot_and_export_accept_the_message_flags(tmp_path, capsys):
    csv = tmp_path / "a.csv"
    assert main(["export", "--csv", str(csv), "--steps", "2", "--no-progress"]) == 0
    assert "wrote" in capsys.readouterr().out
    assert main(["export", "--csv", str(csv), "--steps", "2", "--quiet", "--overwrite"]) == 0
    assert capsys.readouterr().out == ""


def test_export_usd_with_a_camera(tmp_path, capsys):
    pxr = pytest.importorskip("pxr")
    out = tmp_path / "walk.usda"
    assert main(["export", "--usd", str(out), "--steps", "2", "--fps", "24", "--camera", "side"]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    stage = pxr.Usd.Stage.Open(str(out))
    assert stage.GetTimeCodesPerSecond() == 24.0
    assert stage.GetPrimAtPath("/walker/camera").IsA(pxr.UsdGeom.Camera)
    assert main(["export", "--usd", str(tmp_path / "w.usdc"), "--steps", "2", "--camera", "none"]) == 0
    stage = pxr.Usd.Stage.Open(str(tmp_path / "w.usdc"))
    assert not stage.GetPrimAtPath("/walker/camera") and stage.GetTimeCodesPerSecond() == 30.0
    assert main(["export", "--usd", str(tmp_path / "w.abc"), "--steps", "2"]) == 2
    _one_error_line(capsys, "--usd must end in one of .usda, .usdc, .usd")
    assert main(["export", "--usd", str(tmp_path / "w.usd"), "--camera", "top"]) == 2
    _one_error_line(capsys, "--camera must be one of 45, side, front, none")


@pytest.mark.render
def test_render_compositor_frames_and_png(tmp_path, capsys):
    """--half --cryptomatte --layout blender --far-depth --owner --png: every flag reaches the frame files."""
    import OpenEXR
    from PIL import Image

    out = tmp_path / "comp"
    argv = ["render", *TINY, "--view", "side", "--no-preview", "--out", str(out), "--frames", "0:2", "--half",
            "--cryptomatte",
            "--depth", "--layout", "blender", "--far-depth", "1e10", "--owner", "Ada", "--png"]
    assert main(argv) == 0
    assert "wrote 2 EXR frame(s)" in capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == ["frame_0000.exr", "frame_0000.png", "frame_0001.exr",
                                                     "frame_0001.png", "walker_job.json"]
    with OpenEXR.File(str(out / "frame_0001.exr"), separate_channels=True) as f:
        chans = {name: c.pixels.dtype for name, c in f.channels().items()}
    assert chans["ViewLayer.Combined.R"] == np.float16 and chans["ViewLayer.Depth.Z"] == np.float32
    assert chans["ViewLayer.CryptoObject00.R"] == np.float32
    im = read_exr(out / "frame_0001.exr")
    assert im.attributes["owner"] == "Ada" and im.depth.max() == np.float32(1e10)
    assert "head" in im.cryptomatte.names()
    with Image.open(out / "frame_0001.png") as png:
        assert png.mode == "RGBA" and png.size == (48, 36)
    assert main(["render", *TINY, "--no-preview", "--out", str(tmp_path / "p"), "--frames", "3", "--png",
                 "--no-exr"]) == 0
    assert "wrote 1 PNG frame(s)" in capsys.readouterr().out
    assert sorted(p.name for p in (tmp_path / "p").iterdir()) == ["frame_0003.png", "walker_job.json"]


def test_parse_frames_reads_python_slices():
    from mitsuba_scenes.cli_walk import parse_frames

    assert parse_frames(None, 10) is None
    assert parse_frames("0:10:3", 10) == [0, 3, 6, 9] and parse_frames("::4", 10) == [0, 4, 8]
    assert parse_frames("7:", 10) == [7, 8, 9] and parse_frames("-2:", 10) == [8, 9]
    assert parse_frames("4", 10) == [4] and parse_frames("-1", 10) == [9]
    for bad in ("10", "-11", "3:3", "1:2:0", "1:2:-1", "a", "1:2:3:4"):
        with pytest.raises(ValueError, match="--frames"):
            parse_frames(bad, 10)


# ---- the system says no: one line naming the path, exit 2, nothing partial left ------------------------------

def _walker(args, cwd, **kw):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "walker", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=120, **kw)


def test_a_file_size_limit_during_an_exr_write_is_one_line(tmp_path):
    """`ulimit -f 4` (4 KiB): OpenEXR's RuntimeError becomes the OSError it is: one line, exit 2, no file."""
    import resource

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))

    run = _walker(["render", "--out", "e", "--size", "32x24", "--steps", "1", "--samples-per-step", "2",
                   "--no-progress", "--workers", "1", "--float32"], tmp_path, preexec_fn=limit)
    assert run.returncode == 2, run.stderr
    assert run.stderr.strip().splitlines() == ["walker: error: --out 'e': could not write the EXR file: File too large"]
    assert list((tmp_path / "e").iterdir()) == []


def test_names_the_system_refuses_are_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["render", *TINY, "--out", "x" * 300]) == 2
    _one_error_line(capsys, "File name too long", "x" * 300)
    assert main(["export", "--bvh", "y" * 300 + ".bvh", "--steps", "1"]) == 2
    _one_error_line(capsys, "--bvh", "too long")
    assert main(["render", *TINY, "--out", "bad\udcff"]) == 2  # an undecodable byte, as os.fsdecode passes it
    _one_error_line(capsys, "--out must be a UTF-8 file name", "bad\\udcff")
    assert list(tmp_path.iterdir()) == []


def test_a_sweep_nested_50000_deep_is_one_line(tmp_path, capsys):
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 50_000 + "]" * 50_000 + "\n")
    assert main(["sweep", str(deep), *TINY, "--out", str(tmp_path / "s")]) == 2
    _one_error_line(capsys, "nests arrays or tables too deeply")
    (tmp_path / "latin1.toml").write_bytes(b'[[shots]]\nkind = "view"\nview = "caf\xe9"\n')
    assert main(["sweep", str(tmp_path / "latin1.toml"), *TINY, "--out", str(tmp_path / "s")]) == 2
    _one_error_line(capsys, "is not UTF-8 text")
    assert not (tmp_path / "s").exists()


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0, reason="mknod of a device needs root")
def test_overwrite_never_replaces_a_device_node(tmp_path, capsys):
    """As root `walker export --bvh /dev/full --overwrite` once turned the device into a text file."""
    import stat

    node = tmp_path / "mynull"
    os.mknod(node, stat.S_IFCHR | 0o644, os.makedev(1, 3))
    assert main(["export", "--bvh", str(node), "--steps", "1", "--overwrite"]) == 2
    _one_error_line(capsys, "is not a regular file", "only regular files are replaced")
    assert stat.S_ISCHR(os.lstat(node).st_mode)


# ---- a render is a job: Ctrl-C keeps the frames, the same command resumes, --overwrite replaces the old job ----

@pytest.mark.render
def test_ctrl_c_keeps_the_finished_frames_and_the_same_command_resumes(tmp_path, capsys, monkeypatch):
    import mitsuba_scenes.worker as worker_mod

    real, calls, stop_at = worker_mod.render_job, [], [3]

    def interrupted_at_the_third(job):
        calls.append(job.path)
        if len(calls) in stop_at:
            raise KeyboardInterrupt
        return real(job)

    monkeypatch.setattr(worker_mod, "render_job", interrupted_at_the_third)
    out = tmp_path / "frames"
    argv = ["render", *TINY, "--out", str(out)]
    assert main(argv) == 130
    err = capsys.readouterr().err.strip().splitlines()
    n = 26  # 1 step, 25 samples per step
    assert err == [f"walker: interrupted: 2 of {n} frames kept in {out}/; run the same command again to resume"]
    assert sorted(p.name for p in out.iterdir()) == ["frame_0000.exr", "frame_0001.exr", "walker_job.json"]
    calls.clear()
    stop_at.clear()
    assert main(argv) == 0
    stdout = capsys.readouterr().out
    assert len(calls) == n - 2
    assert f"wrote {n} EXR frame(s) to {out}/: frame_0000.exr .. frame_{n - 1:04d}.exr (2 kept from an earlier run)" \
        in stdout
    assert f"{n + 3} file(s)" in stdout


@pytest.mark.render
def test_four_steps_then_two_with_overwrite_leaves_only_the_new_walk(tmp_path, capsys):
    out = tmp_path / "frames"
    tiny = ["--size", "16x12", "--samples-per-step", "3", "--workers", "1", "--no-progress", "--out", str(out)]
    assert main(["render", "--steps", "4", *tiny]) == 0
    assert main(["render", "--steps", "2", *tiny]) == 2
    assert "another job (walk 13 frames" in capsys.readouterr().err
    assert main(["render", "--steps", "2", *tiny, "--overwrite"]) == 0
    stdout = capsys.readouterr().out
    names = sorted(p.name for p in out.iterdir() if p.name != "walker_job.json")
    assert names == sorted([*(f"frame_{k:04d}.exr" for k in range(7)), "preview.png", "sequence.gif", "strobe.png"])
    assert "wrote 7 EXR frame(s)" in stdout and f"{len(names)} file(s)" in stdout and "kept" not in stdout


def test_export_refuses_one_file_for_two_outputs(tmp_path, capsys):
    same = tmp_path / "x.txt"
    assert main(["export", "--bvh", str(same), "--csv", str(same), "--steps", "1"]) == 2
    _one_error_line(capsys, "--bvh and --csv name the same file")
    assert not same.exists()


def test_plot_names_the_flag_for_a_bad_suffix_and_out_refuses_a_dangling_link(tmp_path, capsys):
    assert main(["plot", "--out", str(tmp_path / "p.xyz"), "--steps", "2"]) == 2
    _one_error_line(capsys, "--out: path must end in a format matplotlib writes")
    link = tmp_path / "gone"
    link.symlink_to(tmp_path / "nowhere")
    assert main(["render", *TINY, "--out", str(link)]) == 2
    _one_error_line(capsys, "exists and is not a folder (a link to nothing)")


@pytest.mark.render
def test_float32_flag_writes_float32_colour_and_half_is_the_default(tmp_path, capsys):
    import walker
    from mitsuba_scenes.exr import read_exr
    from mitsuba_scenes.mitsuba import render_frame
    from mitsuba_scenes.scene import describe

    base = ["render", *TINY, "--no-preview", "--frames", "0"]
    assert main([*base, "--out", str(tmp_path / "f32"), "--float32"]) == 0
    assert main([*base, "--out", str(tmp_path / "half")]) == 0
    motion = walker.walk(walker.HumanModel(), 1.3, 1, samples_per_step=25, fps=None)
    raw = render_frame(describe(motion, 0, "45", 48, 36))
    assert read_exr(tmp_path / "f32" / "frame_0000.exr").rgb.tobytes() == raw.tobytes()
    assert read_exr(tmp_path / "half" / "frame_0000.exr").rgb.tobytes() == \
        raw.astype(np.float16).astype(np.float32).tobytes()
    capsys.readouterr()
    assert main([*base, "--out", str(tmp_path / "x"), "--float32", "--half"]) == 2
    _one_error_line(capsys, "--half", "not allowed with argument --float32")
