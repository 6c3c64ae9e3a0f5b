"""Motion.save / Motion.load: npz round trip, atomic no-overwrite writes, validation of loaded files (on the
rigid random skeleton of the ``synthetic_motion`` fixture, conftest.py)."""

from __future__ import annotations

import json
import os
import zipfile

import numpy as np
import pytest

from walker import PARENTS, Motion


def assert_motions_equal(a: Motion, b: Motion) -> None:
    assert a.segments == b.segments
    for name in ("times", "centers", "semi_axes", "rotations", "body", "anchors"):
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None), name
        if x is not None:
            assert x.dtype == y.dtype and np.array_equal(x, y), name
    for group in ("joints", "phase", "contact"):
        ma, mb = getattr(a, group), getattr(b, group)
        assert list(ma) == list(mb), group
        for key in ma:
            assert ma[key].dtype == mb[key].dtype and np.array_equal(ma[key], mb[key]), (group, key)
    assert dict(a.meta) == dict(b.meta)


def test_synthetic_skeleton_is_rigid(synthetic_motion):
    """Guards the fixture: each joint stays at its constant offset in the parent's frame."""
    m = synthetic_motion()
    p = m.centers + np.einsum("fsij,sj->fsi", m.rotations, m.anchors)
    off = np.asarray(m.meta["offsets_m"])
    for k, j in enumerate(PARENTS):
        if j >= 0:
            local = np.einsum("fji,fj->fi", m.rotations[:, j], p[:, k] - p[:, j])
            np.testing.assert_allclose(local, np.broadcast_to(off[k], local.shape), atol=1e-12)


def test_round_trip_is_exact(synthetic_motion, tmp_path):
    m = synthetic_motion()
    out = m.save(tmp_path / "walk.npz")
    assert out == tmp_path / "walk.npz" and out.is_file()
    back = Motion.load(out)
    assert_motions_equal(m, back)
    assert back.phase["right"].dtype == np.int64 and back.contact["left"].dtype == bool
    assert back.meta["flags"] == [True, False] and back.meta["source"] == "synthetic"


def test_round_trip_per_frame_semi_axes_and_no_anchors(synthetic_motion, tmp_path):
    m = synthetic_motion(n_frames=5)
    semi = np.broadcast_to(m.semi_axes, (5, 16, 3)).copy()
    m2 = Motion(times=m.times, segments=m.segments, centers=m.centers, semi_axes=semi, rotations=m.rotations,
                joints=m.joints, body=m.body, phase=m.phase, contact=m.contact, anchors=None,
                meta={"speed_m_s": np.float64(1.3), "steps": np.int64(2), "arr": np.arange(3)})
    back = Motion.load(m2.save(tmp_path / "m.npz"))
    assert back.anchors is None
    assert back.semi_axes.shape == (5, 16, 3) and np.array_equal(back.semi_axes, semi)
    assert back.meta == {"speed_m_s": 1.3, "steps": 2, "arr": [0, 1, 2]}


def test_saved_file_needs_no_pickle(synthetic_motion, tmp_path):
    path = synthetic_motion(n_frames=4).save(tmp_path / "m.npz")
    with np.load(path, allow_pickle=False) as npz:
        for key in npz.files:
            assert npz[key].dtype != object, key
        meta = json.loads(str(npz["meta_json"]))
    assert meta["cycle_s"] == 1.0


def test_refuses_to_overwrite(synthetic_motion, tmp_path):
    path = tmp_path / "m.npz"
    path.write_bytes(b"precious")
    m = synthetic_motion(n_frames=4)
    with pytest.raises(FileExistsError, match="overwrite=True"):
        m.save(path)
    assert path.read_bytes() == b"precious"
    m.save(path, overwrite=True)
    assert_motions_equal(m, Motion.load(path))
    assert sorted(os.listdir(tmp_path)) == ["m.npz"], "no temporary files left behind"


def test_failed_write_leaves_nothing(synthetic_motion, tmp_path):
    m = synthetic_motion(n_frames=4)
    bad = Motion(times=m.times, segments=m.segments, centers=m.centers, semi_axes=m.semi_axes,
                 rotations=m.rotations, joints=m.joints, body=m.body, phase=m.phase, contact=m.contact,
                 anchors=m.anchors, meta={"model": object()})
    with pytest.raises(ValueError, match="meta"):
        bad.save(tmp_path / "m.npz")
    assert os.listdir(tmp_path) == []


def test_missing_file_raises(tmp_path):
    with pytest.raises(FileNotFoundError):
        Motion.load(tmp_path / "absent.npz")


def test_missing_folder_raises(synthetic_motion, tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        synthetic_motion(n_frames=3).save(tmp_path / "nope" / "m.npz")


def _rewrite_without(src, dst, key):
    with np.load(src, allow_pickle=False) as npz:
        arrays = {k: npz[k] for k in npz.files if k != key}
    np.savez(dst, **arrays)


@pytest.mark.parametrize("key", ["times", "centers", "rotations", "segments", "meta_json", "format",
                                 "joints.right_leg", "phase.left", "contact.right"])
def test_missing_key_is_named(synthetic_motion, tmp_path, key):
    src = synthetic_motion(n_frames=4).save(tmp_path / "m.npz")
    dst = tmp_path / "cut.npz"
    _rewrite_without(src, dst, key)
    with pytest.raises(ValueError, match=f"missing key '{key}'"):
        Motion.load(dst)


def test_wrong_shapes_and_foreign_files_rejected(synthetic_motion, tmp_path):
    src = synthetic_motion(n_frames=4).save(tmp_path / "m.npz")
    with np.load(src, allow_pickle=False) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["centers"] = arrays["centers"][:, :15]
    np.savez(tmp_path / "bad.npz", **arrays)
    with pytest.raises(ValueError, match="centers must have shape"):
        Motion.load(tmp_path / "bad.npz")
    arrays["format"] = np.array("something else")
    np.savez(tmp_path / "fmt.npz", **arrays)
    with pytest.raises(ValueError, match="format"):
        Motion.load(tmp_path / "fmt.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match=r"is not a saved walker.Motion \(not a zip archive"):
        Motion.load(tmp_path / "junk.npz")
    arrays["format"] = np.array("walker.Motion/1")
    arrays["times"] = np.array([None, 1, 2, 3], dtype=object)
    np.savez(tmp_path / "obj.npz", **arrays)
    with pytest.raises(ValueError, match="'times.npy' holds dtype object"):
        Motion.load(tmp_path / "obj.npz")
    with zipfile.ZipFile(src) as z:
        assert "meta_json.npy" in z.namelist()


def test_real_walk_round_trip(tmp_path):
    """A walker.walk result survives save/load; meta comes back as JSON would give it (tuples -> lists)."""
    from walker import HumanModel, walk

    m = walk(HumanModel(height=1.6), 1.1, 2, samples_per_step=25)
    back = Motion.load(m.save(tmp_path / "walk.npz"))
    normalised = Motion(times=m.times, segments=m.segments, centers=m.centers, semi_axes=m.semi_axes,
                        rotations=m.rotations, joints=m.joints, body=m.body, phase=m.phase, contact=m.contact,
                        anchors=m.anchors, meta=json.loads(_meta_json(m.meta)))
    assert_motions_equal(normalised, back)
    assert back.meta["speed_m_s"] == m.meta["speed_m_s"]


def _meta_json(meta) -> str:
    return json.dumps({k: (v.item() if isinstance(v, np.generic) else v) for k, v in meta.items()})


def test_motion_refuses_rotations_that_are_not_rotations(synthetic_motion):
    from dataclasses import replace

    m = synthetic_motion(n_frames=4)
    with pytest.raises(ValueError, match="rotations must be rotation matrices"):
        replace(m, rotations=m.rotations * 2.0)
    mirrored = m.rotations.copy()
    mirrored[..., :, 0] *= -1.0
    with pytest.raises(ValueError, match="rotations must be rotation matrices"):
        replace(m, rotations=mirrored)
    with pytest.raises(ValueError, match="semi_axes must be finite and positive"):
        replace(m, semi_axes=-m.semi_axes)


def test_contract_constants_match_the_model(short_walk):
    """walker._contract cannot import walker.gait (which imports Motion): its copies of the joint counts and
    the number of leg phases must match the real ones."""
    from walker import JOINT_GROUPS, PHASES
    from walker._contract import JOINT_SIZES, N_PHASES, SIDES

    assert list(JOINT_SIZES) == list(JOINT_GROUPS) and N_PHASES == len(PHASES)
    assert {k: v.shape[1] for k, v in short_walk.joints.items()} == dict(JOINT_SIZES)
    assert tuple(short_walk.phase) == tuple(short_walk.contact) == SIDES


def test_compressed_archives_load_too(synthetic_motion, tmp_path):
    """np.savez_compressed of the same arrays (deflated members, one in Fortran order) loads."""
    m = synthetic_motion(n_frames=5)
    with np.load(m.save(tmp_path / "m.npz"), allow_pickle=False) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["centers"] = np.asfortranarray(arrays["centers"])  # stored in Fortran order
    np.savez_compressed(tmp_path / "z.npz", **arrays)
    with zipfile.ZipFile(tmp_path / "z.npz") as z:
        assert {i.compress_type for i in z.infolist()} == {zipfile.ZIP_DEFLATED}
    assert_motions_equal(m, Motion.load(tmp_path / "z.npz"))


def test_save_refuses_what_load_would_refuse(tmp_path, monkeypatch):
    """Motion.load reads at most walker._npz.MAX_TOTAL_BYTES; save says so before writing a file it cannot read."""
    import walker
    import walker.motion as motion_module

    m = walker.walk(walker.HumanModel(height=1.6), 1.1, 1, samples_per_step=10)
    monkeypatch.setattr(motion_module, "MAX_TOTAL_BYTES", 10_000)
    with pytest.raises(ValueError, match="that Motion.load reads"):
        m.save(tmp_path / "big.npz")
    assert list(tmp_path.iterdir()) == []
