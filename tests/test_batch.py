"""Batch jobs (``mitsuba_scenes.batch``, ``walker batch``): a grid x walks into one folder tree with one manifest
(parameters, checksums, timings, versions), ground truth checked against the rendered segment-id channel,
resuming, and errors that name the sequence and key before anything renders."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

import walker
from mitsuba_scenes import ground_truth as gt
from mitsuba_scenes.batch import BATCH_MANIFEST, batch, load_batch
from mitsuba_scenes.exr import read_exr
from mitsuba_scenes.render import render_sequence

pytestmark = pytest.mark.render

SPEC = {
    "defaults": {"size": "160x120", "steps": 1, "fps": 20, "segment_ids": True, "ground_truth": True},
    "grid": {"speed": [1.0, 1.4], "view": ["45", "side"]},
    "walk": [{"name": "straight"}, {"name": "turn", "waypoints": [[0, 0], [1.5, 0], [2.5, 1]], "steps": 3}],
}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("batch")
    return out, batch(SPEC, out, workers=2, progress=False)


def test_one_folder_per_sequence_and_one_manifest(run):
    out, doc = run
    names = [f"{w}_speed-{v}_view-{view}" for w in ("straight", "turn") for v in ("1", "1.4")
             for view in ("45", "side")]
    assert [s["name"] for s in doc["sequences"]] == names
    assert sorted(p.name for p in out.iterdir()) == sorted([*names, BATCH_MANIFEST])  # no lock left
    on_disk = json.loads((out / BATCH_MANIFEST).read_text())
    assert on_disk == json.loads(json.dumps(doc)) and on_disk["format"] == "walker batch 1"
    assert on_disk["status"] == "complete" and on_disk["frames_done"] == on_disk["frames_total"] > 0
    assert {"walker", "mitsuba", "drjit", "numpy", "OpenEXR", "python"} <= set(on_disk["software"])
    for s in on_disk["sequences"]:
        assert s["status"] == "complete" and len(s["frames"]) == s["frames_total"]
        assert s["params"]["speed"] == float(s["name"].split("speed-")[1].split("_")[0])
        assert s["timings_s"]["frames_rendered"] == s["frames_total"]
        for f in s["frames"]:
            data = (out / f["file"]).read_bytes()
            assert f["bytes"] == len(data) and f["sha256"] == hashlib.sha256(data).hexdigest()


def test_a_sequence_is_the_render_of_its_walk(run, tmp_path):
    out, doc = run
    s = next(s for s in doc["sequences"] if s["name"] == "turn_speed-1.4_view-side")
    motion = walker.walk(walker.HumanModel(height=1.75), 1.4, 3, path=walker.Path(np.array([[0, 0], [1.5, 0], [2.5, 1]],
                                                                                        dtype=float)), fps=20)
    files = render_sequence(motion, tmp_path, "side", 160, 120, workers=1, progress=False, segment_ids=True)
    frames = [p for p in files if p.name.startswith("frame_")]
    assert [f"{s['name']}/{p.name}" for p in frames] == [f["file"] for f in s["frames"]]
    assert all((out / f["file"]).read_bytes() == p.read_bytes() for f, p in zip(s["frames"], frames))


def test_ground_truth_lands_on_the_segment_id_channel(run):
    out, doc = run
    checked = centre = 0
    for s in doc["sequences"]:
        assert s["ground_truth"]["file"] == f"{s['name']}/{gt.GROUND_TRUTH_NAME}"
        truth = json.loads((out / s["ground_truth"]["file"]).read_text())
        assert truth["info"]["format"] == gt.FORMAT
        assert [im["file_name"] for im in truth["images"]] == [Path(f["file"]).name for f in s["frames"]]
        for image, ann in zip(truth["images"], truth["annotations"]):
            exr = read_exr(out / s["name"] / image["file_name"])
            names = list(exr.attributes["segment_names"])
            ids = exr.segment_id
            for k, (x, y, v) in enumerate(np.array(ann["keypoints"]).reshape(-1, 3)):
                if v != 2:
                    continue
                own = {names.index(n) + 1 for n in gt.KEYPOINT_SEGMENTS[gt.KEYPOINTS[k]]}
                i, j = int(np.floor(x + 0.5)), int(np.floor(y + 0.5))
                around = set(ids[max(j - 1, 0):j + 2, max(i - 1, 0):i + 2].ravel().tolist())
                assert around & own, (s["name"], image["file_name"], gt.KEYPOINTS[k])
                checked += 1
                centre += int(ids[j, i]) in own
    assert checked > 500 and centre > 0.8 * checked


def test_rerun_keeps_everything_and_renders_what_is_missing(run):
    out, doc = run
    s = doc["sequences"][1]
    missing = out / s["frames"][2]["file"]
    missing.unlink()
    again = batch(SPEC, out, workers=1, progress=False)
    t = {x["name"]: x["timings_s"] for x in again["sequences"]}
    assert t[s["name"]]["frames_rendered"] == 1 and t[s["name"]]["frames_kept"] == s["frames_total"] - 1
    assert all(v["frames_rendered"] == 0 for k, v in t.items() if k != s["name"])
    def content(d):
        return [[(f["file"], f["bytes"], f["sha256"]) for f in x["frames"]] for x in d["sequences"]]

    assert content(again) == content(doc)  # the same bytes, the missing frame rendered again


def test_a_failed_sequence_fails_the_batch_and_the_rerun_finishes_it(tmp_path, monkeypatch):
    spec = {"defaults": {"size": "32x24", "steps": 1, "fps": 10, "preview": False}, "grid": {"speed": [1.0, 1.2, 1.4]}}
    import mitsuba_scenes.render as render

    original = render.render_sequence

    def failing(motion, out_dir, *a, **k):
        if Path(out_dir).name == "speed-1.2":
            raise RuntimeError("disk on fire")
        return original(motion, out_dir, *a, **k)

    monkeypatch.setattr(render, "render_sequence", failing)
    with pytest.raises(RuntimeError, match="disk on fire"):
        batch(spec, tmp_path, workers=1, progress=False, side_by_side=1)
    doc = json.loads((tmp_path / BATCH_MANIFEST).read_text())
    status = {s["name"]: s["status"] for s in doc["sequences"]}
    assert doc["status"] == "failed" and status["speed-1"] == "complete" and status["speed-1.2"] == "failed"
    assert "disk on fire" in next(s["error"] for s in doc["sequences"] if s["name"] == "speed-1.2")
    monkeypatch.setattr(render, "render_sequence", original)
    doc = batch(spec, tmp_path, workers=1, progress=False)
    assert doc["status"] == "complete" and all(s["status"] == "complete" for s in doc["sequences"])
    assert doc["sequences"][0]["timings_s"]["frames_rendered"] == 0  # kept from the first run


def test_toml_file_with_a_relative_sweep(tmp_path):
    (tmp_path / "jobs.toml").write_text('[defaults]\nsize = [32, 24]\nsweep = "shots.toml"\n'
                                        '[grid]\nheight_m = [1.6, 1.9]\n', encoding="utf-8")
    specs = load_batch(tmp_path / "jobs.toml")
    assert [s.name for s in specs] == ["height_m-1.6", "height_m-1.9"]
    assert specs[0].params["sweep"] == str(tmp_path / "shots.toml") and specs[0].params["size"] == [32, 24]
    with pytest.raises(FileNotFoundError, match="sequence 'height_m-1.6': sweep: no sweep file"):
        batch(specs, tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("spec, message", [
    ({"grid": {"speed": 1.3}}, "grid: speed must be a non-empty list"),
    ({"defaults": {"sped": 1.3}}, "defaults: unknown key 'sped'"),
    ({"grid": {"speed": [1.0, "fast"]}}, r"grid.speed\[1\]: speed must be a number"),
    ({"walk": [{"name": "a", "speed": 1.0}], "grid": {"speed": [1.2]}}, "speed is also a grid key"),
    ({"walk": [{"name": "a"}, {"name": "a"}]}, "make the same sequence folder 'a'"),
    ({"walk": [{"name": "../up"}]}, "name must be a folder name"),
    ({"defaults": {"view": "top"}}, "sequence 'sequence': view must be one of 45, side, front"),
    ({"defaults": {"speed": 9.0}}, "sequence 'sequence': "),
    ({"defaults": {"size": "64x0"}}, r"size must be 'WxH' or \[W, H\] pixels, each in \[1, 16384\]"),
    ({"defaults": {"compression": "lzw"}}, "sequence 'sequence': compression must be one of"),
    ({"defaults": {"start": "running"}}, "sequence 'sequence': "),
    ({"jobs": []}, "unknown section 'jobs'"),
])
def test_bad_batches_are_refused_naming_the_key_before_rendering(tmp_path, spec, message):
    with pytest.raises(ValueError, match=message):
        batch(spec, tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists()


def test_cli_batch_lists_and_renders(tmp_path, capsys):
    from mitsuba_scenes.cli import main

    jobs = tmp_path / "jobs.toml"
    jobs.write_text('[defaults]\nsize = "32x24"\nsteps = 1\nfps = 10\n[grid]\nview = ["45", "side"]\n',
                    encoding="utf-8")
    assert main(["batch", str(jobs), "--list"]) == 0
    listed = capsys.readouterr().out.splitlines()
    assert [line.split(":")[0] for line in listed] == ["view-45", "view-side"]
    assert main(["batch", str(jobs), "--out", str(tmp_path / "ds"), "--no-progress", "--workers", "1"]) == 0
    assert "wrote 2 sequence(s)" in capsys.readouterr().out
    assert json.loads((tmp_path / "ds" / BATCH_MANIFEST).read_text())["status"] == "complete"
    assert main(["batch", str(tmp_path / "none.toml")]) == 2
    assert "walker: error: jobs: no batch file at" in capsys.readouterr().err


def test_ctrl_c_records_the_batch_and_says_what_it_kept(tmp_path, monkeypatch):
    import mitsuba_scenes.render as render

    spec = {"defaults": {"size": "32x24", "steps": 1, "fps": 10, "preview": False}, "grid": {"speed": [1.0, 1.2]}}
    original = render.render_sequence

    def interrupted(motion, out_dir, *a, **k):
        if Path(out_dir).name == "speed-1.2":
            raise KeyboardInterrupt
        return original(motion, out_dir, *a, **k)

    monkeypatch.setattr(render, "render_sequence", interrupted)
    with pytest.raises(KeyboardInterrupt) as info:
        batch(spec, tmp_path, workers=1, progress=False)
    doc = json.loads((tmp_path / BATCH_MANIFEST).read_text())
    first = doc["sequences"][0]
    assert doc["status"] == "interrupted" and [s["status"] for s in doc["sequences"]] == ["complete", "interrupted"]
    assert info.value.frames_kept == len(first["frames"]) > 0 and info.value.out_dir == tmp_path
    assert info.value.frames_total == sum(s["frames_total"] for s in doc["sequences"])
    assert not (tmp_path / "walker_job.lock").exists()
