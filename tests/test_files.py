"""walker.files: the one atomic writer (whole files or nothing; never clobbering; regular files only)."""

from __future__ import annotations

import os
import stat

import pytest

from walker.files import check_target, write_atomic


def _names(folder):
    return sorted(p.name for p in folder.iterdir())


def _writers(payload: bytes):
    """The same write through both calling conventions: a file object, and a path (``to_path=True``)."""
    def via_file(f):
        f.write(payload)

    def via_path(name):
        with open(name, "wb") as fh:
            fh.write(payload)

    return [({}, via_file), ({"to_path": True}, via_path)]


@pytest.mark.parametrize("kw, write", _writers(b"data"), ids=["file", "path"])
def test_writes_whole_file_with_umask_permissions(tmp_path, kw, write):
    old = os.umask(0o022)
    try:
        p = write_atomic(tmp_path / "out.bin", write, **kw)
    finally:
        os.umask(old)
    assert p == tmp_path / "out.bin" and p.read_bytes() == b"data"
    assert stat.S_IMODE(p.stat().st_mode) == 0o644  # not mkstemp's 0600: other users and web servers read it
    assert _names(tmp_path) == ["out.bin"]


@pytest.mark.parametrize("to_path", [False, True])
def test_a_failed_write_leaves_nothing_and_keeps_the_old_file(tmp_path, to_path):
    def boom(target):
        if to_path:
            with open(target, "wb") as fh:
                fh.write(b"half")
        else:
            target.write(b"half")
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError, match="disk on fire"):
        write_atomic(tmp_path / "x.bin", boom, to_path=to_path)
    assert _names(tmp_path) == []
    (tmp_path / "x.bin").write_bytes(b"old")
    with pytest.raises(RuntimeError):
        write_atomic(tmp_path / "x.bin", boom, overwrite=True, to_path=to_path)
    assert (tmp_path / "x.bin").read_bytes() == b"old"
    assert _names(tmp_path) == ["x.bin"]


def test_existing_file_needs_overwrite(tmp_path):
    target = tmp_path / "x.bin"
    target.write_bytes(b"precious")
    with pytest.raises(FileExistsError, match="overwrite=True"):
        write_atomic(target, lambda f: f.write(b"new"))
    assert target.read_bytes() == b"precious"
    write_atomic(target, lambda f: f.write(b"new"), overwrite=True)
    assert target.read_bytes() == b"new" and _names(tmp_path) == ["x.bin"]


def test_a_file_appearing_during_the_write_is_not_clobbered(tmp_path):
    target = tmp_path / "f.bin"

    def racing(f):
        f.write(b"new")
        target.write_bytes(b"someone else")

    with pytest.raises(FileExistsError):
        write_atomic(target, racing)
    assert target.read_bytes() == b"someone else"
    assert _names(tmp_path) == ["f.bin"]


def test_missing_and_non_folder_parents(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        write_atomic(tmp_path / "nope" / "f.bin", lambda f: f.write(b"x"))
    (tmp_path / "file").write_bytes(b"")
    with pytest.raises(NotADirectoryError, match="not a folder"):
        check_target(tmp_path / "file" / "f.bin")


def test_read_only_folder(tmp_path, monkeypatch):
    ro = tmp_path / "ro"
    ro.mkdir()
    real = os.access  # root ignores permission bits (CI runs as root): refuse writes there explicitly
    monkeypatch.setattr(os, "access", lambda p, m, *a, **k: False if m & os.W_OK and str(p).startswith(str(ro))
                        else real(p, m, *a, **k))
    with pytest.raises(PermissionError, match="not writable"):
        write_atomic(ro / "f.bin", lambda f: f.write(b"x"))


def _fifo(p):
    os.mkfifo(p)


def _symlink(p):
    (p.parent / "target.bin").write_bytes(b"linked")
    p.symlink_to(p.parent / "target.bin")


@pytest.mark.parametrize("make, error", [(_fifo, ValueError), (_symlink, ValueError),
                                         (lambda p: p.mkdir(), IsADirectoryError)], ids=["fifo", "symlink", "folder"])
def test_only_regular_files_are_ever_replaced(tmp_path, make, error):
    """With overwrite=True a FIFO, a symbolic link or a folder stays what it is (a device node the same way:
    root could otherwise turn /dev/null into a text file)."""
    target = tmp_path / "special"
    make(target)
    before = os.lstat(target).st_mode
    with pytest.raises(error, match="special"):
        write_atomic(target, lambda f: f.write(b"x"), overwrite=True)
    assert os.lstat(target).st_mode == before
    assert not [n for n in _names(tmp_path) if n.endswith(".tmp")]
    if make is _symlink:
        assert (tmp_path / "target.bin").read_bytes() == b"linked"


def test_long_names_leave_room_for_the_temporary_suffix(tmp_path):
    """The temporary name adds 14 characters (as mkstemp's), so a 240-character name is written."""
    name = "x" * 236 + ".bin"
    assert write_atomic(tmp_path / name, lambda f: f.write(b"x")).read_bytes() == b"x"
    assert _names(tmp_path) == [name]


@pytest.mark.parametrize("overwrite", ["False", "yes", 1, None])
def test_overwrite_must_be_a_bool_never_a_truthy_string(tmp_path, overwrite):
    """`overwrite="False"` is truthy: it used to replace the file."""
    target = tmp_path / "keep.txt"
    target.write_text("mine")
    with pytest.raises(ValueError, match="overwrite must be True or False"):
        write_atomic(target, lambda f: f.write(b"new"), overwrite=overwrite)
    assert target.read_text() == "mine"


@pytest.mark.parametrize("path, match", [(123, "path must be a file name"), ("", "path must name a file"),
                                         ("bad\0name", "NUL")])
def test_paths_that_are_not_file_names_are_refused(path, match):
    with pytest.raises(ValueError, match=match):
        check_target(path)


@pytest.mark.parametrize("kw, write", _writers(b"data"), ids=["file", "path"])
def test_durable_writes_fsync_the_file_and_folder_and_not_durable_ones_do_not(tmp_path, monkeypatch, kw, write):
    synced = []
    real = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: (synced.append(os.fstat(fd).st_mode), real(fd)))
    write_atomic(tmp_path / "a.bin", write, **kw)
    assert [stat.S_ISDIR(m) for m in synced] == [False, True]  # the file, then its folder
    synced.clear()
    write_atomic(tmp_path / "b.bin", write, **kw, durable=False)
    assert synced == [] and (tmp_path / "b.bin").read_bytes() == b"data"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.bin", "b.bin"]  # no temporary either way


@pytest.mark.render
def test_render_frames_are_not_fsynced_but_the_manifest_and_previews_are(tmp_path, monkeypatch, short_walk):
    from mitsuba_scenes.render import render_sequence

    synced = []
    real = os.fsync

    def spy(fd):
        synced.append(os.readlink(f"/proc/self/fd/{fd}"))
        return real(fd)

    monkeypatch.setattr(os, "fsync", spy)
    render_sequence(short_walk, tmp_path, "45", 32, 24, frames=[0, 1], workers=1, progress=False, png=True)
    names = {os.path.basename(p) for p in synced}
    assert not any(".frame_" in n or n.startswith("frame_") for n in names), names
    assert any("walker_job.json" in n for n in names) and any("preview.png" in n for n in names)
