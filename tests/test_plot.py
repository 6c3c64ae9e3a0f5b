"""walker.plot: joint-angle profiles over one gait cycle (cf. the paper's Figs. 9 and 10)."""

from __future__ import annotations

import os
import sys
from dataclasses import replace

import numpy as np
import pytest

from walker.plot import gait_cycle_frames, joint_profiles, plot_joint_profiles

pytest.importorskip("matplotlib")


def test_cycle_is_found_from_heel_strikes(synthetic_motion):
    """Synthetic phases: right heel strike at t = 0 and t = 1 s (cycle 1 s, 0.04 s frames -> frames 0, 25)."""
    m = synthetic_motion(n_frames=60, dt=0.04)
    assert gait_cycle_frames(m, "right") == (0, 25)
    i0, i1 = gait_cycle_frames(m, "left")  # left heel strikes half a cycle later
    assert m.times[i0] == pytest.approx(0.52) and m.times[i1] == pytest.approx(1.52)


def test_cycle_falls_back_to_meta_cycle_s(synthetic_motion):
    m = synthetic_motion(n_frames=60, dt=0.04)
    only_one = {"right": np.where(np.arange(60) < 3, 0, 1), "left": m.phase["left"]}
    assert gait_cycle_frames(replace(m, phase=only_one), "right") == (0, round(m.meta["cycle_s"] / 0.04))
    short = synthetic_motion(n_frames=20, dt=0.04)
    with pytest.raises(ValueError, match="less than one gait cycle"):
        gait_cycle_frames(short)
    with pytest.raises(ValueError, match="no gait cycle"):
        gait_cycle_frames(replace(short, meta={}))
    with pytest.raises(ValueError, match="side must be"):
        gait_cycle_frames(m, "middle")


def test_profiles_are_the_joint_angles_in_degrees(synthetic_motion):
    m = synthetic_motion(n_frames=60, dt=0.04)
    x, q = joint_profiles(m, "leg")
    assert x[0] == 0.0 and x[-1] == pytest.approx(100.0) and len(x) == 26
    np.testing.assert_allclose(q["right"], np.degrees(m.joints["right_leg"][:26]), atol=1e-12)
    _, raw = joint_profiles(m, "leg", mirror_left=False)
    np.testing.assert_allclose(raw["left"], np.degrees(m.joints["left_leg"][:26]), atol=1e-12)
    # Mirrored left: c - q (legs c = 180, 0, 180, 0, 180, 180 deg), on the branch nearest the right curve.
    c = np.array([180.0, 0, 180, 0, 180, 180])
    want = c - np.degrees(m.joints["left_leg"][:26])
    turns = (q["left"] - want) / 360.0
    np.testing.assert_allclose(turns, np.round(turns), atol=1e-12)
    assert np.all(np.abs(q["left"].mean(axis=0) - q["right"].mean(axis=0)) <= 180.0 + 1e-9)
    t, q_all = joint_profiles(m, "arm", cycle=False)
    np.testing.assert_array_equal(t, m.times)
    assert q_all["left"].shape == (60, 6)


def test_angles_near_180_degrees_do_not_jump(synthetic_motion):
    """A joint oscillating about pi (as hip theta3 = 180 deg - flexion does) wraps in (-pi, pi]; the plot
    shows it continuous around +180 deg."""
    m = synthetic_motion(n_frames=30)
    legs = m.joints["right_leg"].copy()
    raw = np.pi + 0.3 * np.sin(np.linspace(0, 2 * np.pi, 30))
    legs[:, 2] = np.angle(np.exp(1j * raw))
    assert np.abs(np.diff(legs[:, 2])).max() > np.pi  # the stored angle does jump
    joints = dict(m.joints, right_leg=legs)
    _, q = joint_profiles(replace(m, joints=joints), "leg", cycle=False)
    np.testing.assert_allclose(q["right"][:, 2], np.degrees(raw), atol=1e-9)


def test_figure_layout_and_line_data(synthetic_motion):
    m = synthetic_motion(n_frames=60, dt=0.04)
    fig = plot_joint_profiles(m)
    axes = fig.get_axes()
    assert len(axes) == 12
    knee = axes[3 * 2]  # row 3 (theta4), column 0 (legs)
    right, left = knee.get_lines()[:2]
    np.testing.assert_allclose(right.get_ydata(), np.degrees(m.joints["right_leg"][:26, 3]))
    np.testing.assert_allclose(left.get_ydata(), -np.degrees(m.joints["left_leg"][:26, 3]))
    np.testing.assert_allclose(left.get_xdata()[[0, -1]], [0.0, 100.0])
    assert right.get_label() == "right" and left.get_linestyle() == "--"
    assert left.get_label() == "left, mirrored (c − θ)"
    toe = knee.get_lines()[2]  # right toe off: first swing frame, t = 0.6 s of the 1 s cycle
    assert toe.get_xdata()[0] == pytest.approx(60.0)
    assert axes[1].get_title() == "Arms (cf. Fig. 10)"
    assert len(plot_joint_profiles(m, limbs=("arm",)).get_axes()) == 6


@pytest.mark.parametrize("suffix,magic", [(".png", b"\x89PNG\r\n\x1a\n"), (".pdf", b"%PDF"), (".svg", b"<?xml"),
                                          (".jpg", b"\xff\xd8\xff"), (".JPEG", b"\xff\xd8\xff"),
                                          (".tif", b"II*\x00"), (".webp", b"RIFF")])
def test_writes_each_format(synthetic_motion, tmp_path, suffix, magic):
    m = synthetic_motion(n_frames=30)
    path = tmp_path / f"profiles{suffix}"
    plot_joint_profiles(m, path, dpi=40, figsize=(6, 5))
    assert path.read_bytes().startswith(magic)
    assert os.listdir(tmp_path) == [path.name]


def test_png_size_follows_figsize_and_dpi(synthetic_motion, tmp_path):
    from PIL import Image

    path = tmp_path / "p.png"
    plot_joint_profiles(synthetic_motion(n_frames=30), path, dpi=50, figsize=(8, 6))
    with Image.open(path) as im:
        assert im.size == (400, 300)


def test_bad_input(synthetic_motion, tmp_path):
    m = synthetic_motion(n_frames=30)
    with pytest.raises(ValueError, match=r"path must end in a format matplotlib writes \(.*\.jpg.*\.png"):
        plot_joint_profiles(m, tmp_path / "p.bmp")
    with pytest.raises(ValueError, match="limbs must be distinct names"):
        plot_joint_profiles(m, limbs=("leg", "tail"))
    with pytest.raises(ValueError, match="dpi must be an integer"):
        plot_joint_profiles(m, dpi=0)
    joints = {k: v for k, v in m.joints.items() if k != "left_arm"}
    with pytest.raises(ValueError, match="'left_arm'"):
        plot_joint_profiles(replace(m, joints=joints))
    (tmp_path / "p.png").write_bytes(b"old")
    with pytest.raises(FileExistsError, match="overwrite=True"):
        plot_joint_profiles(m, tmp_path / "p.png")
    assert (tmp_path / "p.png").read_bytes() == b"old"
    plot_joint_profiles(m, tmp_path / "p.png", overwrite=True, dpi=30)
    assert (tmp_path / "p.png").read_bytes().startswith(b"\x89PNG")


def test_missing_matplotlib_names_the_extra(synthetic_motion, monkeypatch):
    for name in [n for n in sys.modules if n == "matplotlib" or n.startswith("matplotlib.")]:
        monkeypatch.setitem(sys.modules, name, None)
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(ImportError, match=r'pip install "walker\[plot\]"'):
        plot_joint_profiles(synthetic_motion(n_frames=30))


def test_real_walk_cycle_and_toe_off():
    """A 2-step walk is one gait cycle: right heel strike at frame 0 and at the last frame; the right toe-off
    line sits at the planner's stance fraction (within one sample, 100/50 %)."""
    from walker import HumanModel, walk

    m = walk(HumanModel(height=1.75), 1.3, 2, samples_per_step=25)
    assert gait_cycle_frames(m) == (0, m.n_frames - 1)
    fig = plot_joint_profiles(m, limbs=("leg",))
    knee = fig.get_axes()[3]
    right = knee.get_lines()[0]
    np.testing.assert_allclose(right.get_ydata(), np.degrees(m.joints["right_leg"][:, 3]), atol=1e-9)
    toe_off = knee.get_lines()[2].get_xdata()[0]
    assert abs(toe_off - 100 * m.meta["stance_fraction"]) <= 100 / (m.n_frames - 1)


def test_real_walk_mirrored_left_is_the_right_half_a_cycle_later():
    """Symmetric straight walking (paper Secs. 3.2-3.3): mirrored, the left profile is the right one shifted
    by half a cycle (one step, 25 samples), for legs and arms."""
    from walker import HumanModel, walk

    m = walk(HumanModel(height=1.75), 1.3, 2, samples_per_step=25)
    assert m.meta.get("symmetric") is True
    for limb in ("leg", "arm"):
        _, q = joint_profiles(m, limb, cycle=False)
        np.testing.assert_allclose(q["left"][25:], q["right"][:-25], atol=1e-6)


def test_importing_walker_does_not_import_matplotlib():
    """matplotlib is an optional extra: only making a plot imports it."""
    import subprocess

    code = "import sys, walker, walker.plot; print('matplotlib' in sys.modules)"
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=root)
    assert out.stdout.strip() == "False"


def test_clinical_report_has_nine_panels_with_both_sides_and_the_norms(tmp_path):
    import walker
    from walker import clinical
    from walker.plot import plot_clinical

    m = walker.walk(walker.HumanModel(1.7), 1.2, 6, 20)
    fig = plot_clinical(m, tmp_path / "clinical.png")
    assert (tmp_path / "clinical.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    axes = fig.axes
    assert len(axes) == 9
    for ax, name in zip(axes, clinical.PANELS):
        labels = [line.get_label() for line in ax.get_lines()]
        assert any(lab.startswith("right") for lab in labels) and any(lab.startswith("left") for lab in labels)
        y = [line for line in ax.get_lines() if line.get_label().startswith("right")][0].get_ydata()
        np.testing.assert_allclose(y, clinical.cycles(m, "right").mean[name])
    knee = axes[clinical.PANELS.index("knee_flexion")]
    assert len(knee.patches) == 3  # loading peak, stance minimum and swing peak boxes
    assert "Perry & Burnfield" in fig._supxlabel.get_text()


@pytest.mark.parametrize("kw, match", [({"cycle": "False"}, "cycle must be True or False"),
                                       ({"mirror_left": None}, "mirror_left must be True or False"),
                                       ({"figsize": (0, 5)}, "figsize must be in"),
                                       ({"figsize": (float("nan"), 5)}, "figsize must be in"),
                                       ({"figsize": 5}, r"figsize must be \(width, height\)"),
                                       ({"limbs": "leg"}, "limbs must be distinct names")])
def test_plot_options_are_checked(synthetic_motion, tmp_path, kw, match):
    with pytest.raises(ValueError, match=match):
        plot_joint_profiles(synthetic_motion(n_frames=30), tmp_path / "p.png", **kw)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("bad", [None, "walk.npz", {}, 5])
def test_plots_refuse_what_is_not_a_motion(tmp_path, bad):
    from walker.plot import plot_clinical

    for plot in (plot_joint_profiles, plot_clinical):
        with pytest.raises(ValueError, match="motion must be a walker.Motion"):
            plot(bad, tmp_path / "p.png")
