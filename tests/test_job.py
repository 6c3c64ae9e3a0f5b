"""A render is a job (mitsuba_scenes.job): it resumes after an interruption, re-renders damaged frames, replaces
another job without splicing, refuses naming the difference, locks its folder and removes its own leftovers."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

import mitsuba_scenes.render as render_mod
from mitsuba_scenes.exr import read_exr
from mitsuba_scenes.job import LOCK_NAME, MANIFEST_NAME, FolderLockedError
from mitsuba_scenes.outputs import frame_filename, is_complete
from mitsuba_scenes.render import PREVIEW_NAMES, render_sequence

pytestmark = pytest.mark.render

W, H = 16, 12


def _walk(steps: int, samples_per_step: int):
    import walker

    return walker.walk(walker.HumanModel(), 1.3, steps, samples_per_step=samples_per_step)


@pytest.fixture(scope="module")
def motion():
    return _walk(1, 8)  # 9 frames


def _render(motion, out, **kwargs):
    return render_sequence(motion, out, kwargs.pop("view", "45"), kwargs.pop("width", W), kwargs.pop("height", H),
                           workers=1, progress=False, **kwargs)


def _contents(out: Path, manifest: bool = False) -> dict:
    return {p.name: p.read_bytes() for p in sorted(out.iterdir()) if manifest or p.name != MANIFEST_NAME}


def _mtimes(out: Path) -> dict:
    return {p.name: p.stat().st_mtime_ns for p in out.iterdir()}


def _frames(n: int, frames, suffix: str = ".exr") -> list[str]:
    return [frame_filename(f, n, suffix) for f in frames]


class _Calls:
    """The frames ``worker.render_job`` was asked for; ``fail_at`` = k raises ``error`` at the k-th call (1-based)."""

    def __init__(self):
        self.names: list[str] = []
        self.fail_at: int | None = None
        self.error: type[BaseException] = KeyboardInterrupt

    def reset(self, fail_at=None, error=KeyboardInterrupt):
        self.names, self.fail_at, self.error = [], fail_at, error


@pytest.fixture
def calls(monkeypatch):
    c = _Calls()
    real = render_mod.worker.render_job

    def counted(job):
        c.names.append(Path(job.path).name)
        if c.fail_at is not None and len(c.names) == c.fail_at:
            raise c.error("simulated")
        return real(job)

    monkeypatch.setattr(render_mod.worker, "render_job", counted)
    return c


# --- resume ----------------------------------------------------------------------------------------------------
def test_an_interrupted_job_keeps_its_frames_and_resumes(motion, tmp_path, calls):
    ref = _render(motion, tmp_path / "ref")
    out = tmp_path / "out"
    calls.reset(fail_at=4)
    with pytest.raises(KeyboardInterrupt) as info:
        _render(motion, out)
    assert (info.value.frames_kept, info.value.frames_total, info.value.out_dir) == (3, 9, out)
    assert sorted(os.listdir(out)) == [*_frames(9, range(3)), MANIFEST_NAME]  # no temporary, no lock
    kept = {n: (out / n).stat().st_mtime_ns for n in _frames(9, range(3))}

    calls.reset()
    files = _render(motion, out)
    assert calls.names == _frames(9, range(3, 9))  # only the rest is rendered
    assert [p.name for p in files] == [p.name for p in ref]  # every file of the job
    assert [p.name for p in files.kept] == _frames(9, range(3))
    assert {n: (out / n).stat().st_mtime_ns for n in kept} == kept
    assert _contents(out) == _contents(tmp_path / "ref")  # frames and previews as an uninterrupted run's
    assert json.loads((out / MANIFEST_NAME).read_text())["status"] == "complete"

    calls.reset()
    before = _mtimes(out)
    again = _render(motion, out)  # done: nothing to render, nothing written
    assert calls.names == [] and _mtimes(out) == before
    assert [p.name for p in again] == [p.name for p in ref] and again.kept == list(again)


def test_missing_previews_of_a_finished_job_are_written_from_its_frames(motion, tmp_path, calls):
    ref = tmp_path / "ref"
    _render(motion, ref)
    out = tmp_path / "out"
    _render(motion, out)
    (out / "sequence.gif").unlink()
    calls.reset()
    files = _render(motion, out)
    assert calls.names == [] and len(files.kept) == 9  # no frame rendered: the GIF's images read back
    assert _contents(out) == _contents(ref)


def test_a_link_or_folder_at_a_frame_name_is_refused_before_anything_is_written(motion, tmp_path, calls):
    (tmp_path / "elsewhere.exr").write_bytes(b"not mine to replace")
    (tmp_path / "frame_0001.exr").symlink_to(tmp_path / "elsewhere.exr")
    with pytest.raises(ValueError, match="frame_0001.exr.*not a regular file"):
        _render(motion, tmp_path, frames=[0, 1], overwrite=True)
    (tmp_path / "frame_0001.exr").unlink()
    (tmp_path / "frame_0001.exr").mkdir()
    with pytest.raises(IsADirectoryError, match="frame_0001.exr"):
        _render(motion, tmp_path, frames=[0, 1], overwrite=True)
    assert calls.names == [] and sorted(os.listdir(tmp_path)) == ["elsewhere.exr", "frame_0001.exr"]


def test_damaged_frames_are_rendered_again(motion, tmp_path, calls):
    ref = tmp_path / "ref"
    _render(motion, ref, png=True)
    out = tmp_path / "out"
    _render(motion, out, png=True)
    exr = out / frame_filename(4, 9)
    exr.write_bytes(exr.read_bytes()[:-50])  # truncated: the header still reads
    (out / frame_filename(6, 9)).write_bytes(b"")
    (out / frame_filename(7, 9)).unlink()
    png = out / frame_filename(2, 9, ".png")
    png.write_bytes(png.read_bytes()[:-12])
    assert not is_complete(exr) and not is_complete(png) and is_complete(out / frame_filename(3, 9))
    calls.reset()
    _render(motion, out, png=True)
    assert calls.names == _frames(9, [2, 4, 6, 7])
    assert _contents(out) == _contents(ref)


# --- another job: refused, or replaced whole with overwrite ---------------------------------------------------
def test_overwrite_with_a_shorter_walk_leaves_no_frame_of_the_old_one(tmp_path):
    long, short = _walk(4, 3), _walk(2, 3)  # 13 and 7 frames
    out = tmp_path / "out"
    _render(long, out)
    before = _contents(out, manifest=True)
    with pytest.raises(FileExistsError, match=r"another job \(walk 13 frames \(sha256 \w+\) there, 7 frames "
                                              r"\(sha256 \w+\) here; also frames\).*overwrite=True"):
        _render(short, out)
    assert _contents(out, manifest=True) == before
    files = _render(short, out, overwrite=True)
    want = [*_frames(7, range(7)), *PREVIEW_NAMES.values()]
    assert [p.name for p in files] == want
    assert sorted(os.listdir(out)) == sorted([*want, MANIFEST_NAME])
    assert {read_exr(out / n).attributes["motion_frames"] for n in _frames(7, range(7))} == {7}


def test_an_interrupted_overwrite_leaves_only_the_new_jobs_frames(tmp_path, calls):
    long, short = _walk(4, 3), _walk(2, 3)
    out = tmp_path / "out"
    _render(long, out)
    calls.reset(fail_at=3)
    with pytest.raises(KeyboardInterrupt):
        _render(short, out, overwrite=True)
    assert sorted(os.listdir(out)) == [*_frames(7, range(2)), MANIFEST_NAME]  # no mix of two walks
    calls.reset()
    _render(short, out, overwrite=True)  # the same command again resumes
    assert calls.names == _frames(7, range(2, 7))


@pytest.mark.parametrize("kwargs, difference", [
    ({"width": 32, "height": 24}, "size 16x12 there, 32x24 here"),
    ({"view": "side"}, "view 45 there, side here"),
    ({"half": False}, "half True there, False here"),
    ({"frames": [0, 1]}, "frames 0, 1, 2 there, 0, 1 here"),
    ({"png": True}, "frame files EXR there, EXR + PNG here"),
    ({"track": False}, 'scene options {} there, {"track": false} here'),
])
def test_another_job_is_refused_naming_the_difference(motion, tmp_path, calls, kwargs, difference):
    _render(motion, tmp_path, frames=[0, 1, 2])
    before, mtimes = _contents(tmp_path, manifest=True), _mtimes(tmp_path)
    calls.reset()
    with pytest.raises(FileExistsError) as info:
        _render(motion, tmp_path, **{"frames": [0, 1, 2], **kwargs})
    message = str(info.value)
    assert f"holds files of another job ({difference}" in message and "\n" not in message, message
    assert calls.names == [] and _contents(tmp_path, manifest=True) == before and _mtimes(tmp_path) == mtimes


def test_frame_files_of_no_job_are_never_spliced_into(motion, tmp_path):
    """Frames of an earlier version (no manifest): refused as today, and refused even with overwrite when this
    job would leave some of them beside its own frames."""
    (tmp_path / "frame_0000.exr").write_bytes(b"old")
    with pytest.raises(FileExistsError, match="frame_0000.exr.*already exist.*overwrite=True"):
        _render(motion, tmp_path, frames=[0, 1], preview=False)
    (tmp_path / "frame_0005.exr").write_bytes(b"old")
    with pytest.raises(FileExistsError, match=r"frame files of no job there \(frame_0005.exr\).*mix two sequences"):
        _render(motion, tmp_path, frames=[0, 1], preview=False, overwrite=True)
    (tmp_path / "frame_0005.exr").unlink()
    _render(motion, tmp_path, frames=[0, 1], preview=False, overwrite=True)  # the same names: replaced
    assert sorted(os.listdir(tmp_path)) == [*_frames(9, [0, 1]), MANIFEST_NAME]
    assert is_complete(tmp_path / "frame_0000.exr")


def test_frame_name_widths_of_two_jobs_never_meet(tmp_path):
    """10,001 motion frames are named with 5 digits, 3 with 4 (frame_0000.exr stays the common name): one job
    folder holds one job's frames, so both widths are never in it."""
    assert frame_filename(7, 10_000) == "frame_0007.exr" and frame_filename(7, 10_001) == "frame_00007.exr"
    long, short = _walk(1, 10_000), _walk(1, 2)
    _render(long, tmp_path, frames=[0], preview=False)
    assert sorted(os.listdir(tmp_path)) == ["frame_00000.exr", MANIFEST_NAME]
    with pytest.raises(FileExistsError, match=r"walk 10001 frames .* there, 3 frames"):
        _render(short, tmp_path, frames=[0], preview=False)
    _render(short, tmp_path, frames=[0], preview=False, overwrite=True)
    assert sorted(os.listdir(tmp_path)) == ["frame_0000.exr", MANIFEST_NAME]
    (tmp_path / MANIFEST_NAME).unlink()  # as if written by an earlier version: frames of no job
    with pytest.raises(FileExistsError, match=r"frame files of no job there \(frame_0000.exr\)"):
        _render(long, tmp_path, frames=[0], preview=False, overwrite=True)


def test_a_manifest_that_cannot_be_read_is_refused_or_replaced_with_overwrite(motion, tmp_path):
    (tmp_path / MANIFEST_NAME).write_text('{"format": "walker render job 1", "frames": [[0, 3')
    with pytest.raises(FileExistsError, match=f"{MANIFEST_NAME}' is no job manifest this walker reads .*overwrite"):
        _render(motion, tmp_path, frames=[0])
    assert os.listdir(tmp_path) == [MANIFEST_NAME]
    _render(motion, tmp_path, frames=[0], preview=False, overwrite=True)
    assert json.loads((tmp_path / MANIFEST_NAME).read_text())["status"] == "complete"


# --- the folder lock --------------------------------------------------------------------------------------------
def _lock(folder: Path, pid: int, host: str | None = None) -> str:
    folder.mkdir(exist_ok=True)
    text = json.dumps({"pid": pid, "host": host or socket.gethostname()})
    (folder / LOCK_NAME).write_text(text)
    return text


def _gone_pid() -> int:
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    return gone.pid


def test_a_held_lock_makes_a_second_render_fail_at_once(motion, tmp_path, calls):
    """While a render holds the lock (flock) a second one fails at once, naming the holder, and touches nothing."""
    import fcntl

    text = _lock(tmp_path, os.getppid())
    fd = os.open(tmp_path / LOCK_NAME, os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(FolderLockedError) as info:
            _render(motion, tmp_path)
    finally:
        os.close(fd)
    message = str(info.value)
    assert f"pid {os.getppid()}" in message and "being rendered by another walker render" in message
    assert "\n" not in message and calls.names == []
    assert os.listdir(tmp_path) == [LOCK_NAME] and (tmp_path / LOCK_NAME).read_text() == text


@pytest.mark.parametrize("owner", ["gone", "pid-reused", "another-host"])
def test_a_lock_nobody_holds_is_taken_over(motion, tmp_path, owner):
    """A killed render's lock file stays, but its flock ended with the process: taken over, whatever pid it
    names (in a container a new process may have the dead one's pid, e.g. 1) and whatever host."""
    pid = {"gone": _gone_pid(), "pid-reused": os.getppid(), "another-host": 1}[owner]
    _lock(tmp_path, pid, "elsewhere" if owner == "another-host" else None)
    files = _render(motion, tmp_path, frames=[0, 1])
    assert len(files) == 5 and LOCK_NAME not in os.listdir(tmp_path)


def test_a_fifo_where_the_lock_or_manifest_goes_is_refused_not_waited_on(motion, tmp_path):
    for name in (LOCK_NAME, MANIFEST_NAME):
        folder = tmp_path / name.replace(".", "_")
        folder.mkdir()
        os.mkfifo(folder / name)
        with pytest.raises((ValueError, FileExistsError), match="not a regular file"):
            _render(motion, folder)


def test_two_renders_at_once_into_one_folder(tmp_path, capsys):
    """The second fails at once with one line; the first renders on, unharmed."""
    from mitsuba_scenes.cli import main

    out = tmp_path / "out"
    argv = ["render", "--steps", "2", "--size", "64x48", "--workers", "1", "--no-progress", "--out", str(out)]
    root = str(Path(__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")]))}
    first = subprocess.Popen([sys.executable, "-m", "walker", *argv], env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not (out / MANIFEST_NAME).exists() and first.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        t = time.perf_counter()
        assert main(argv) == 2
        assert time.perf_counter() - t < 5
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "is being rendered by another walker render" in err[0], err
    finally:
        stdout, stderr = first.communicate(timeout=120)
    assert first.returncode == 0, stderr
    frames = sorted(p.name for p in out.glob("frame_*.exr"))
    assert f"wrote {len(frames)} EXR frame(s)" in stdout
    assert frames == [f"frame_{k:04d}.exr" for k in range(len(frames))]
    assert sorted(os.listdir(out)) == sorted([*frames, *PREVIEW_NAMES.values(), MANIFEST_NAME])


# --- leftovers of a killed run ----------------------------------------------------------------------------------
def test_stale_temporaries_of_the_jobs_files_are_removed(motion, tmp_path):
    ours = [".frame_0001.exr.0badf00d.tmp", ".preview.png.12345678.tmp", f".{MANIFEST_NAME}.abcdef01.tmp"]
    others = [".notes.txt.0badf00d.tmp", ".frame_0001.exr.tmp", ".frame_0005.exr.0badf00d.tmp"]
    for name in ours + others:
        (tmp_path / name).write_bytes(b"partial")
    _render(motion, tmp_path, frames=[0, 1])
    left = sorted(n for n in os.listdir(tmp_path) if n.startswith("."))
    assert left == sorted(others)


# --- bad arguments, refused before anything is written ----------------------------------------------------------
@pytest.mark.parametrize("kwargs, match", [
    ({"frames": {0: 1}}, "frames must be None or an ordered sequence of frame indices .* got a dict"),
    ({"frames": {0, 1}}, "frames must be None or an ordered sequence of frame indices .* got a set"),
    ({"timings": []}, r"timings must be None or a dict .* got \[\]"),
    ({"out_dir": ""}, "out_dir must name a folder, got an empty string"),
    ({"out_dir": None}, "out_dir must be a folder name"),
    ({"motion": None}, "motion must be a walker.Motion, got NoneType"),
])
def test_bad_arguments_are_refused_naming_them(motion, tmp_path, monkeypatch, calls, kwargs, match):
    monkeypatch.chdir(tmp_path)
    args = {"motion": motion, "out_dir": tmp_path / "out", **kwargs}
    with pytest.raises(ValueError, match=match):
        render_sequence(args.pop("motion"), args.pop("out_dir"), "45", W, H, workers=1, progress=False, **args)
    assert calls.names == [] and os.listdir(tmp_path) == []
