"""Stopping a pooled render: SIGTERM and SIGHUP stop `walker render --workers 2` as Ctrl-C does (one line on
stderr, exit 128 + the signal's number), its workers die with it, even on SIGKILL, and never hold its pipes; the
signal helpers of ``mitsuba_scenes._spawn``; ``--workers`` capped to the cores and the memory.

The command-line tests run ``python -m walker`` on 2,001 frames of 64x48 (still rendering when the signal
arrives) and find its workers and multiprocessing's resource tracker in /proc before they signal it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from mitsuba_scenes import _spawn
from mitsuba_scenes._spawn import Terminated, deferred_signals, fitting_workers, terminating_signals

ROOT = Path(__file__).resolve().parents[1]

linux = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="finds processes in /proc")

#: Long enough to be still rendering when the signal arrives (40 steps: 2,001 frames).
LONG = ["render", "--size", "64x48", "--steps", "40", "--workers", "2", "--no-preview", "--no-progress"]

#: Seconds a child may take to die after its parent did (the death signal takes ~0.05 s here, the poll 0.5 s).
DIE_S = 3.0


def _stat(pid: int) -> list[str] | None:
    """Fields of /proc/<pid>/stat after the command name (state, ppid, ...); None for no such process."""
    try:
        with open(f"/proc/{pid}/stat", encoding="utf-8", errors="replace") as f:
            return f.read().rpartition(")")[2].split()
    except OSError:
        return None


def _children(pid: int) -> set[int]:
    out = set()
    for entry in os.listdir("/proc"):
        if entry.isdigit() and (fields := _stat(int(entry))) is not None and fields[1] == str(pid):
            out.add(int(entry))
    return out


def _alive(pid: int) -> bool:
    fields = _stat(pid)
    return fields is not None and fields[0] != "Z"  # a zombie has died: it only waits to be reaped


def _still_alive_after(pids, seconds: float) -> list[int]:
    deadline = time.monotonic() + seconds
    while (alive := [p for p in pids if _alive(p)]) and time.monotonic() < deadline:
        time.sleep(0.02)
    return alive


def _start_render(out: Path, group: bool = False) -> tuple[subprocess.Popen, set[int]]:
    """A pooled render, once it wrote its first frame, and its children (two workers, the resource tracker)."""
    p = subprocess.Popen([sys.executable, "-m", "walker", *LONG, "--out", str(out)], cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=group)
    deadline = time.monotonic() + 60
    while not any(out.glob("frame_*.exr")):
        if p.poll() is not None or time.monotonic() > deadline:
            p.kill()
            pytest.fail(f"the render did not start (exit {p.returncode}): {p.communicate()[1].decode()}")
        time.sleep(0.02)
    children = _children(p.pid)
    assert len(children) >= 3, children  # 2 workers + the resource tracker
    return p, children


@linux
@pytest.mark.render
@pytest.mark.parametrize("signum, group", [(signal.SIGTERM, False), (signal.SIGHUP, True), (signal.SIGINT, True)],
                         ids=["TERM", "HUP-to-the-group", "INT-to-the-group"])
def test_a_signal_stops_the_render_like_ctrl_c(tmp_path, signum, group):
    """SIGTERM to the parent; SIGHUP and SIGINT to the whole process group, as a closed terminal and Ctrl-C send
    them: the parent alone reacts (the workers ignore both), with one line and exit 128 + signum, and nothing
    it started outlives it or holds its pipes."""
    p, children = _start_render(tmp_path / "out", group)
    t0 = time.monotonic()
    (os.killpg if group else os.kill)(p.pid, signum)
    _, err = p.communicate(timeout=30)  # returns at EOF on both pipes: no child holds them
    took = time.monotonic() - t0
    lines = err.decode().strip().splitlines()
    assert p.returncode == 128 + signum, err.decode()
    assert len(lines) == 1 and lines[0].startswith("walker: "), err.decode()  # no worker's traceback
    assert took < 10, took
    assert _still_alive_after(children, DIE_S) == []


@linux
@pytest.mark.render
def test_workers_die_with_a_killed_parent_and_release_its_pipe(tmp_path):
    """SIGKILL leaves the parent no cleanup: the workers die by their death signal, the resource tracker when
    they are gone, and a reader of the parent's stdout (``walker render ... | cat``) sees EOF at once."""
    p, children = _start_render(tmp_path / "out")
    t0 = time.monotonic()
    p.kill()
    p.communicate(timeout=30)  # EOF on stdout and stderr
    assert time.monotonic() - t0 < DIE_S
    assert _still_alive_after(children, DIE_S) == []


#: A worker-to-be that calls ``init_worker`` without the Linux death signal (``sys.platform`` set to another
#: system), leaving its parent's poll as the only way to notice the parent's death.
_ORPHAN = """
import os, sys, time
sys.platform = "darwin"
from mitsuba_scenes._spawn import init_worker
init_worker(os.getppid())
print("ready", flush=True)
time.sleep(60)
"""

#: Its parent: starts it, prints its pid and waits.
_PARENT = f"""
import subprocess, sys, time
child = subprocess.Popen([sys.executable, "-c", {_ORPHAN!r}], stdout=subprocess.PIPE)
child.stdout.readline()
print(child.pid, flush=True)
time.sleep(60)
"""


@linux
def test_a_worker_without_the_death_signal_notices_its_parent_is_gone():
    parent = subprocess.Popen([sys.executable, "-c", _PARENT], cwd=ROOT, stdout=subprocess.PIPE)
    try:
        child = int(parent.stdout.readline())
        assert _alive(child)
        parent.kill()
        parent.wait()
        assert _still_alive_after([child], 2 * _spawn.PARENT_POLL_S + 1.0) == []
    finally:
        parent.kill()


def test_a_worker_whose_parent_is_already_gone_exits_at_once():
    code = "from mitsuba_scenes._spawn import init_worker; init_worker(1); print('working')"  # pid 1: not its parent
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60,
                       check=False)
    assert r.returncode == _spawn.EXIT_ORPHANED and "working" not in r.stdout, r.stderr


def _wait_for_signal():
    """Long enough for a signal sent to this process to be handled (the main thread runs the handlers)."""
    for _ in range(30):
        time.sleep(0.01)


@pytest.mark.skipif(not hasattr(signal, "SIGHUP"), reason="POSIX signals")
def test_terminating_signals_raise_terminated_and_restore_the_handlers():
    before = signal.getsignal(signal.SIGTERM)
    assert before == signal.SIG_DFL  # else the test would not show the handler
    with pytest.raises(Terminated) as info, terminating_signals() as caught:
        os.kill(os.getpid(), signal.SIGTERM)
        _wait_for_signal()
    assert isinstance(info.value, KeyboardInterrupt) and info.value.signum == caught.signum == signal.SIGTERM
    assert signal.getsignal(signal.SIGTERM) == before


@pytest.mark.skipif(not hasattr(signal, "SIGHUP"), reason="POSIX signals")
def test_terminating_signals_leave_ignored_signals_and_other_threads_alone():
    old = signal.signal(signal.SIGHUP, signal.SIG_IGN)  # as under nohup
    try:
        with terminating_signals():
            assert signal.getsignal(signal.SIGHUP) == signal.SIG_IGN
            assert signal.getsignal(signal.SIGTERM) != signal.SIG_DFL
    finally:
        signal.signal(signal.SIGHUP, old)
    seen = []

    def in_a_thread():
        with terminating_signals():
            seen.append(signal.getsignal(signal.SIGTERM))

    t = threading.Thread(target=in_a_thread)
    t.start()
    t.join()
    assert seen == [signal.SIG_DFL]


@pytest.mark.skipif(not hasattr(signal, "SIGUSR1"), reason="POSIX signals")
def test_deferred_signals_arrive_on_the_way_out():
    got = []
    old = signal.signal(signal.SIGUSR1, lambda s, frame: got.append(s))
    try:
        with deferred_signals((signal.SIGUSR1,)):
            os.kill(os.getpid(), signal.SIGUSR1)
            _wait_for_signal()
            assert got == []
        assert got == [signal.SIGUSR1]
        with pytest.raises(Terminated), terminating_signals(), deferred_signals():
            os.kill(os.getpid(), signal.SIGTERM)
            _wait_for_signal()
            got.append("deferred")
        assert got[-1] == "deferred"
    finally:
        signal.signal(signal.SIGUSR1, old)


# --- --workers capped to the cores and the memory ------------------------------------------------------------


def test_workers_are_capped_to_the_cores_and_the_memory(monkeypatch):
    monkeypatch.setattr(_spawn.os, "cpu_count", lambda: 2)
    monkeypatch.setattr(_spawn, "available_memory", lambda: None)
    assert fitting_workers(64, 640, 480) == (2, "this machine has 2 cores")
    assert fitting_workers(2, 640, 480) == (2, None)
    need = _spawn.worker_bytes(8192, 4096)
    assert 2.4e9 < need < 2.7e9 and _spawn.worker_bytes(8192, 4096, extra_channels=True) > 4e9  # measured peaks
    monkeypatch.setattr(_spawn, "available_memory", lambda: 4e9)
    n, why = fitting_workers(2, 8192, 4096)
    assert n == 1 and f"~{need / 1e9:.2f} GB for 8192x4096 frames" in why and "4.0 GB" in why
    monkeypatch.setattr(_spawn, "available_memory", lambda: 0)
    assert fitting_workers(2, 64, 48)[0] == 1  # never none


def test_available_memory_is_plausible():
    free = _spawn.available_memory()
    assert free is None or 0 <= free < 1 << 50


@pytest.mark.render
def test_the_command_line_notes_a_capped_workers(tmp_path, capsys, monkeypatch):
    from mitsuba_scenes.cli import main

    monkeypatch.setattr(_spawn.os, "cpu_count", lambda: 1)
    tiny = ["render", "--size", "32x24", "--steps", "1", "--samples-per-step", "3", "--no-preview", "--no-progress"]
    assert main([*tiny, "--workers", "3", "--out", str(tmp_path / "a")]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["walker: note: rendering with 1 worker, not --workers 3: this machine has 1 core"]
    assert main([*tiny, "--workers", "3", "--quiet", "--out", str(tmp_path / "b")]) == 0
    assert capsys.readouterr().err == ""
