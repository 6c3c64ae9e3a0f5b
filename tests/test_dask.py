"""render_sequence on executors: a Dask LocalCluster (2 worker processes x 1 thread) and concurrent.futures pools.

Frames are byte-identical to ``workers=1`` whether the workers write them or send them back; a worker killed
mid-frame (SIGKILL, a half-written temporary left behind) is survived with every frame written once; a frame
that fails twice fails the job in one line naming the frame and the worker's error, and the job then resumes on
the cluster. Worker behaviour is changed through Dask worker plugins that patch ``worker.render_job`` inside
the workers (``worker.remote_frame`` looks it up at call time); this module is pickled by value so the
workers need not import it.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import multiprocessing
import os
import signal
import sys
from pathlib import Path

import cloudpickle
import pytest
from distributed import WorkerPlugin

import walker
from mitsuba_scenes import _dask
from mitsuba_scenes.executors import FrameFailedError, dask_plugin
from mitsuba_scenes.worker import prepare_worker
from mitsuba_scenes.job import MANIFEST_NAME
from mitsuba_scenes.render import frame_filename, render_sequence

pytestmark = pytest.mark.render

W, H = 64, 48
cloudpickle.register_pickle_by_value(sys.modules[__name__])


@pytest.fixture(scope="module")
def motion():
    return walker.walk(walker.HumanModel(), 1.3, 2, samples_per_step=5)


@pytest.fixture(scope="module")
def client():
    with _dask.local_client(2) as c:  # LocalCluster(n_workers=2, threads_per_worker=1, processes=True)
        yield c


@pytest.fixture(scope="module")
def serial(motion, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    return {p.name: p.read_bytes() for p in render_sequence(motion, out, "45", W, H, workers=1, progress=False)}


def _same_files(files, serial):
    assert [p.name for p in files] == list(serial)
    for p in files:
        assert p.read_bytes() == serial[p.name], p.name


def _folder(out: Path) -> list[str]:
    return sorted(p.name for p in out.iterdir())


class _Patched(WorkerPlugin):
    """Replaces ``worker.render_job`` in each worker by ``wrap(original, job)``; restores it on teardown."""

    idempotent = False

    def __init__(self, name: str, wrap):
        self.name, self.wrap = name, wrap

    def setup(self, worker):
        from mitsuba_scenes import worker as frames

        self.original = frames.render_job
        frames.render_job = lambda job: self.wrap(self.original, job)

    def teardown(self, worker):
        from mitsuba_scenes import worker as frames

        frames.render_job = self.original


class _patched:
    def __init__(self, client, name, wrap):
        self.client, self.name, self.wrap = client, name, wrap

    def __enter__(self):
        self.client.register_plugin(_Patched(self.name, self.wrap))

    def __exit__(self, *exc):
        self.client.unregister_worker_plugin(self.name)


def _kill_once(frame: int, marker: str):
    def wrap(original, job):
        if job.scene.frame == frame and not os.path.exists(marker):
            Path(marker).touch()
            tmp = Path(job.path).parent / f".{Path(job.path).name}.0badf00d.tmp"  # a walker.files temporary
            tmp.write_bytes(b"v/1\x01 half a frame")
            os.kill(os.getpid(), signal.SIGKILL)
        return original(job)
    return wrap


def _fail(frame: int, log: str):
    def wrap(original, job):
        if job.scene.frame == frame:
            with open(log, "a") as f:
                f.write(f"{os.getpid()}\n")
            raise RuntimeError(f"no light for frame {frame}\non purpose")
        return original(job)
    return wrap


@pytest.mark.parametrize("write_on", ["workers", "client"])
def test_dask_frames_are_byte_identical_to_one_worker(motion, client, serial, tmp_path, write_on):
    files = render_sequence(motion, tmp_path, "45", W, H, executor=client, write_on=write_on, progress=False)
    _same_files(files, serial)
    assert _folder(tmp_path) == sorted([*serial, MANIFEST_NAME])  # no temporaries, no lock
    assert json.loads((tmp_path / MANIFEST_NAME).read_text())["status"] == "complete"


def test_killed_worker_is_survived_with_every_frame_once(motion, client, serial, tmp_path):
    marker = tmp_path.parent / f"{tmp_path.name}.killed"
    frame = motion.n_frames // 2
    with _patched(client, "kill-once", _kill_once(frame, str(marker))):
        files = render_sequence(motion, tmp_path, "45", W, H, executor=client, progress=False)
    assert marker.exists()  # a worker did die on that frame
    _same_files(files, serial)
    assert _folder(tmp_path) == sorted([*serial, MANIFEST_NAME])  # its half-written temporary is gone
    client.wait_for_workers(2, timeout=60)


def test_twice_failed_frame_fails_the_job_in_one_line_then_resumes(motion, client, serial, tmp_path):
    frame, log = 3, tmp_path.parent / f"{tmp_path.name}.attempts"
    with _patched(client, "fail", _fail(frame, str(log))), pytest.raises(FrameFailedError) as info:
        render_sequence(motion, tmp_path, "45", W, H, executor=client, progress=False)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"frame {frame} failed 2 times; last error on ")
    assert "pid " in message and "RuntimeError: no light for frame 3 on purpose" in message
    assert len(log.read_text().split()) == 2  # submitted exactly twice
    manifest = json.loads((tmp_path / MANIFEST_NAME).read_text())
    assert manifest["status"] == "failed"
    assert frame_filename(frame, motion.n_frames) not in _folder(tmp_path)
    assert not [n for n in _folder(tmp_path) if n.endswith(".tmp")]

    files = render_sequence(motion, tmp_path, "45", W, H, executor=client, progress=False)  # the same job: resumes
    done_before = manifest["frames_done"]
    assert done_before > 0 and len(files.kept) >= done_before
    assert frame_filename(frame, motion.n_frames) not in {p.name for p in files.kept}
    _same_files(files, serial)


def test_workers_that_do_not_share_the_folder_fail_naming_write_on_client(motion, client, tmp_path):
    def elsewhere(original, job):  # a worker whose out_dir is another folder than the client's
        import dataclasses
        import tempfile

        private = Path(tempfile.mkdtemp()) / Path(job.path).name
        original(dataclasses.replace(job, path=str(private), png_path=None))
        from mitsuba_scenes.frame_jobs import FrameResult

        return FrameResult(job.path, None, None, {}, None)

    with _patched(client, "elsewhere", elsewhere), pytest.raises(FileNotFoundError, match="write_on='client'"):
        render_sequence(motion, tmp_path, "45", W, H, frames=[0, 1], executor=client, progress=False, preview=False)


@pytest.mark.parametrize("kind", ["threads", "processes"])
def test_concurrent_futures_executors_give_the_same_frames(motion, serial, tmp_path, kind):
    if kind == "threads":
        pool = cf.ThreadPoolExecutor(2)
    else:
        pool = cf.ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn"), initializer=prepare_worker)
    with pool:
        files = render_sequence(motion, tmp_path, "45", W, H, executor=pool, progress=False)
    _same_files(files, serial)


def test_bad_executor_and_write_on_are_refused_by_name(motion, tmp_path):
    with pytest.raises(ValueError, match="executor must be a dask.distributed.Client or a concurrent.futures"):
        render_sequence(motion, tmp_path, "45", W, H, executor="tcp://localhost:8786", progress=False)
    with cf.ThreadPoolExecutor(1) as pool:
        with pytest.raises(ValueError, match="write_on must be one of 'workers', 'client'"):
            render_sequence(motion, tmp_path, "45", W, H, executor=pool, write_on="nfs", progress=False)
        with pytest.raises(ValueError, match="workers .* or executor, not both"):
            render_sequence(motion, tmp_path, "45", W, H, executor=pool, workers=2, progress=False)
    with pytest.raises(ValueError, match="write_on"):
        render_sequence(motion, tmp_path, "45", W, H, write_on="host", progress=False)
    assert not tmp_path.exists() or not list(tmp_path.iterdir())  # refused before anything is written


def test_the_clusters_walker_starts_reuse_freed_memory_and_others_keep_dasks_settings(client, motion,
                                                                                       render_page_faults):
    """``local_client``'s workers get the render pool's malloc settings (``WalkerWorkerPlugin(reuse_freed_memory=
    True)``): a fraction of the page faults of a cluster's worker whose plugin was registered without them, until
    that cluster's client asks for them (which replaces the plugin on the running worker)."""
    import functools
    import logging

    from distributed import Client, LocalCluster

    from mitsuba_scenes.scene import describe

    scene = describe(motion, 3, "45", 640, 480)
    reused = render_page_faults(functools.partial(client.submit, pure=False), scene)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as other:
        other.register_plugin(dask_plugin())  # as rendering on it registers it
        default = render_page_faults(functools.partial(other.submit, pure=False), scene)
        other.register_plugin(dask_plugin(reuse_freed_memory=True))  # asked for later: replaces it
        other.register_plugin(dask_plugin())  # and a render's default registration keeps that one
        assert set(other.run(lambda dask_worker: dask_worker.plugins["walker-render"].reuse_freed_memory).values()) \
            == {True}
        asked = render_page_faults(functools.partial(other.submit, pure=False), scene)
    assert reused < default / 5 and asked < default / 5, (reused, asked, default)
    assert dask_plugin(reuse_freed_memory=True).reuse_freed_memory is True
    with pytest.raises(ValueError, match="reuse_freed_memory must be True or False"):
        dask_plugin(reuse_freed_memory="yes")


def test_local_cluster_listens_on_localhost_only_and_scratch_is_removed():
    with _dask.local_client(1) as c:
        address = c.scheduler.address
        scratch = [w["local_directory"] for w in c.scheduler_info()["workers"].values()]
        assert address.startswith("tcp://127.0.0.1:")
        assert scratch and all("walker-dask-" in str(d) for d in scratch)  # not the working directory
    assert not any(Path(d).exists() for d in scratch)
    with pytest.raises(OSError, match="could not connect to the Dask scheduler at 'tcp://127.0.0.1:9'"):
        _dask.connect("tcp://127.0.0.1:9", timeout_s=2)


def test_cli_dask_local_renders_the_frames_of_one_worker(tmp_path, capsys):
    from mitsuba_scenes.cli import main

    args = ["render", "--steps", "1", "--samples-per-step", "4", "--size", "64x48", "--no-progress"]
    assert main([*args, "--workers", "1", "--out", str(tmp_path / "one")]) == 0
    assert main([*args, "--dask-local", "2", "--write-on", "client", "--out", str(tmp_path / "dask")]) == 0
    one, dask = sorted((tmp_path / "one").glob("frame_*.exr")), sorted((tmp_path / "dask").glob("frame_*.exr"))
    assert one and [p.name for p in one] == [p.name for p in dask]
    assert all(a.read_bytes() == b.read_bytes() for a, b in zip(one, dask))


@pytest.mark.parametrize("flags, message", [
    (["--dask-local", "0"], "--dask-local must be an integer in [1, 256], got 0"),
    (["--dask-local", "2", "--scheduler", "tcp://h:8786"], "--scheduler ADDRESS or --dask-local N, not both"),
    (["--scheduler", "not an address"], "--scheduler must be a Dask scheduler address"),
    (["--dask-local", "2", "--workers", "2"], "--workers sizes the local pool"),
    (["--write-on", "client"], "--write-on only applies with --scheduler or --dask-local"),
])
def test_cli_cluster_flags_are_checked_before_anything_runs(tmp_path, capsys, flags, message):
    from mitsuba_scenes.cli import main

    assert main(["render", "--steps", "1", "--out", str(tmp_path / "x"), *flags]) == 2
    err = capsys.readouterr().err
    assert err.startswith("walker: error: ") and message in err and err.count("\n") == 1
    assert not (tmp_path / "x").exists()


def test_batch_on_the_cluster_matches_the_local_batch(client, tmp_path):
    from mitsuba_scenes.batch import batch

    spec = {"defaults": {"size": "48x36", "steps": 1, "fps": 12, "ground_truth": True},
            "grid": {"view": ["45", "side"], "height_m": [1.6, 1.9]}}
    local = batch(spec, tmp_path / "local", workers=1, progress=False)
    remote = batch(spec, tmp_path / "dask", executor=client, write_on="client", progress=False)
    assert remote["status"] == "complete" and "distributed" in remote["software"]

    def content(doc):
        return [(s["name"], [(f["file"], f["sha256"]) for f in s["frames"]], s["ground_truth"]["sha256"])
                for s in doc["sequences"]]

    assert content(remote) == content(local)


def test_frames_per_task_grows_with_the_slots_and_keeps_two_tasks_per_slot():
    from mitsuba_scenes.executors import TASK_SLOTS, frames_per_task

    assert frames_per_task(1000, TASK_SLOTS) == 1
    assert frames_per_task(1000, 5 * TASK_SLOTS) == 5
    assert frames_per_task(200, 50) == 2 and frames_per_task(10, 50) == 1


def test_several_frames_per_task_same_frames_and_a_failure_is_one_frames(motion, client, serial, tmp_path,
                                                                           monkeypatch):
    from mitsuba_scenes import executors

    monkeypatch.setattr(executors, "TASK_SLOTS", 1)  # 2 slots: 2 frames a task
    assert executors.frames_per_task(motion.n_frames, 2) == 2
    for write_on in ("workers", "client"):
        files = render_sequence(motion, tmp_path / write_on, "45", W, H, executor=client, write_on=write_on,
                                progress=False)
        _same_files(files, serial)
    frame, log = 4, tmp_path / "attempts"
    with _patched(client, "fail-chunked", _fail(frame, str(log))), \
            pytest.raises(FrameFailedError, match=f"frame {frame} "):
        render_sequence(motion, tmp_path / "failing", "45", W, H, executor=client, progress=False)
    assert len(log.read_text().split()) == 2
    names = _folder(tmp_path / "failing")
    assert frame_filename(frame, motion.n_frames) not in names
    assert frame_filename(frame + 1, motion.n_frames) in names  # its task's other frame was delivered
