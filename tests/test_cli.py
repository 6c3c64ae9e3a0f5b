"""The ``walker`` command line (mitsuba_scenes.cli.main): success paths, --help, one-line errors with exit code 2."""

from __future__ import annotations

import os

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
    out = tmp_path / "frames"
    assert main(["render", *TINY, "--no-preview", "--out", str(out)]) == 0
    capsys.readouterr()
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    assert main(["render", *TINY, "--no-preview", "--out", str(out)]) == 2
    _one_error_line(capsys, "already exist", "--overwrite")
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before
    assert main(["render", *TINY, "--no-preview", "--out", str(out), "--overwrite"]) == 0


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
    (["render", "--workers", "0"], ["--workers must be an integer >= 1"]),
    (["render", "--steps", "0"], ["--steps must be an integer >= 1"]),
    (["render", "--compression", "jpeg"], ["compression must be one of"]),
    (["render", "--speed", "fast"], ["--speed", "invalid float value"]),
    (["render", "--frobnicate"], ["unrecognized arguments: --frobnicate"]),
    (["dance"], ["invalid choice: 'dance'"]),
    ([], ["the following arguments are required"]),
    (["export"], ["--bvh"]),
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
    """`walker render --out frames/` alone: a short walk (4 steps x 25 frames) at 640x480, view 45, previews."""
    from mitsuba_scenes.cli import build_parser

    a = build_parser().parse_args(["render", "--out", "frames/"])
    assert (a.size, a.view, a.steps, a.samples_per_step, a.speed, a.height_m) == ("640x480", "45", 4, 25, 1.3, 1.75)
    assert not (a.no_preview or a.depth or a.segment_ids or a.overwrite or a.fixed)
    assert a.workers is None and a.compression == "zip"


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
