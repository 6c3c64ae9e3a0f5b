"""Previews (mitsuba_scenes.preview): sRGB tone map values, PNG and animated GIF files of the right size."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from PIL import Image

from mitsuba_scenes.preview import MIN_DELAY_MS, gif_timing, thumbnail, to_srgb8, write_gif, write_png


def _srgb_formula(x: float) -> int:
    """IEC 61966-2-1 encoding of a linear value in [0, 1], to 8 bits."""
    v = 12.92 * x if x <= 0.0031308 else 1.055 * x ** (1 / 2.4) - 0.055
    return int(round(v * 255))


@pytest.mark.parametrize("x", [0.0, 0.001, 0.0031308, 0.01, 0.05, 0.18, 0.214, 0.5, 0.73, 0.99, 1.0])
def test_srgb_values_follow_the_standard(x):
    assert to_srgb8(np.full((1, 1, 3), x))[0, 0, 0] == _srgb_formula(x)


def test_srgb_known_anchor_values():
    out = to_srgb8(np.array([[[0.0, 0.5, 1.0]]]))
    assert out.tolist() == [[[0, 188, 255]]]  # 0.5 linear is 188/255 in sRGB


def test_srgb_clips_and_handles_nan():
    out = to_srgb8(np.array([[[-1.0, 7.0, np.nan], [np.inf, -np.inf, 0.0]]]))
    assert out.dtype == np.uint8
    assert out.tolist() == [[[0, 255, 0], [255, 0, 0]]]


def test_srgb_is_monotonic_and_exposure_scales():
    x = np.linspace(0, 1, 4096)[None, :, None].repeat(3, axis=2)
    y = to_srgb8(x)[0, :, 0].astype(int)
    assert np.all(np.diff(y) >= 0) and y[0] == 0 and y[-1] == 255
    assert np.array_equal(to_srgb8(x * 0.5, exposure=2.0), to_srgb8(x))


@pytest.mark.parametrize("bad", [0.0, -1.0, np.nan])
def test_srgb_bad_exposure(bad):
    with pytest.raises(ValueError, match="exposure"):
        to_srgb8(np.zeros((2, 2, 3)), exposure=bad)


def test_srgb_bad_shape():
    with pytest.raises(ValueError, match=r"rgb must have shape \(\.\.\., H, W, 3\)"):
        to_srgb8(np.zeros((2, 2, 4)))


def test_half_floats_are_tone_mapped_as_their_float32_values():
    """Float16 input goes through a table: every one of the 65,536 half values (NaN, inf, subnormals and
    negatives included) maps as its float32 value does, also strided views and at other exposures."""
    halves = np.arange(1 << 16, dtype=np.uint16).view(np.float16).reshape(1, -1, 4)[..., :3]  # a strided view
    with np.errstate(invalid="ignore"):  # the signalling NaNs among the halves
        assert np.array_equal(to_srgb8(halves), to_srgb8(halves.astype(np.float32)))
    for x in (0.0, 0.001, 0.0031308, 0.18, 0.5, 1.0):
        assert to_srgb8(np.full((1, 1, 3), x, dtype=np.float16))[0, 0, 0] == _srgb_formula(float(np.float16(x)))
    with np.errstate(invalid="ignore"):  # the signalling NaNs among the halves
        assert np.array_equal(to_srgb8(halves, exposure=0.5), to_srgb8(halves.astype(np.float32) * np.float32(0.5)))


def _block_means(rgb: np.ndarray, f: int) -> np.ndarray:
    h, w = rgb.shape[0] // f, rgb.shape[1] // f
    return rgb[:h * f, :w * f, :3].astype(np.float64).reshape(h, f, w, f, 3).mean(axis=(1, 3))


@pytest.mark.parametrize("factor, shape", [(1, (6, 8)), (2, (48, 64)), (3, (61, 77)), (5, (64, 83))])
def test_thumbnail_is_the_tone_mapped_block_mean(factor, shape):
    rgb = (np.random.default_rng(factor).random((*shape, 4)) * 1.2).astype(np.float32)
    out = thumbnail(rgb, factor)
    assert out.dtype == np.uint8 and out.shape == (shape[0] // factor, shape[1] // factor, 3)
    exact = to_srgb8(_block_means(rgb, factor))
    off = np.abs(out.astype(int) - exact)
    assert off.max() <= 1 and np.count_nonzero(off) <= 0.1 * off.size  # the mean rounded to half precision


def test_thumbnail_of_values_beyond_half_range_is_white_without_a_warning():
    rgb = np.full((4, 4, 3), 1e6, dtype=np.float32)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert np.all(thumbnail(rgb, 2) == 255)


def test_thumbnail_depends_on_the_values_only():
    """A half-float RGBA frame and the float32 RGB its EXR reads back as give the same thumbnail (a resumed job
    makes its GIF from the files)."""
    rgba = (np.random.default_rng(3).random((40, 60, 4)) * 0.9).astype(np.float16)
    assert np.array_equal(thumbnail(rgba, 2), thumbnail(np.ascontiguousarray(rgba[..., :3].astype(np.float32)), 2))
    assert np.array_equal(thumbnail(rgba, 2), thumbnail(rgba[..., :3], 2))


@pytest.mark.parametrize("kwargs, match", [
    ({"rgb": np.zeros((4, 4)), "factor": 2}, r"rgb must have shape \(H, W, 3\) or \(H, W, 4\)"),
    ({"rgb": np.zeros((4, 4, 2)), "factor": 2}, r"rgb must have shape"),
    ({"rgb": np.zeros((4, 4, 3)), "factor": 0}, "factor must be an integer >= 1"),
    ({"rgb": np.zeros((4, 4, 3)), "factor": 2.0}, "factor must be an integer >= 1"),
    ({"rgb": np.zeros((4, 4, 3)), "factor": True}, "factor must be an integer >= 1"),
    ({"rgb": np.zeros((4, 4, 3)), "factor": 5}, "factor 5 is larger than the image"),
    ({"rgb": np.zeros((4, 4, 3), dtype=np.uint8), "factor": 2}, "rgb must be a float array"),
    ({"rgb": np.zeros((4, 4, 3), dtype=complex), "factor": 2}, "rgb must be a float array"),
])
def test_thumbnail_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        thumbnail(**kwargs)


def test_png_has_the_size_and_tone_mapped_pixels(tmp_path):
    rgb = np.random.default_rng(0).random((30, 40, 3)).astype(np.float32)
    p = write_png(tmp_path / "p.png", rgb)
    with Image.open(p) as im:
        assert im.format == "PNG" and im.size == (40, 30) and im.mode == "RGB"
        assert np.array_equal(np.asarray(im), to_srgb8(rgb))


def test_png_keeps_uint8_and_refuses_overwrite(tmp_path):
    img = np.random.default_rng(1).integers(0, 256, (8, 9, 3), dtype=np.uint8)
    p = write_png(tmp_path / "p.png", img)
    before = p.read_bytes()
    with pytest.raises(FileExistsError, match="overwrite"):
        write_png(p, np.zeros((8, 9, 3), np.uint8))
    assert p.read_bytes() == before
    with Image.open(p) as im:
        assert np.array_equal(np.asarray(im), img)
    write_png(p, np.zeros((8, 9, 3), np.uint8), overwrite=True)
    with Image.open(p) as im:
        assert not np.asarray(im).any()
    assert sorted(x.name for x in tmp_path.iterdir()) == ["p.png"]


def _solid_frames(colors, h=24, w=40):
    return [np.broadcast_to(np.array(c, np.uint8), (h, w, 3)).copy() for c in colors]


def test_gif_frames_count_colours_timing_and_loop(tmp_path):
    colors = [(255, 0, 0), (0, 255, 0), (0, 0, 255), (200, 150, 100)]
    p = write_gif(tmp_path / "a.gif", _solid_frames(colors), fps=20)
    with Image.open(p) as im:
        assert im.format == "GIF" and im.size == (40, 24) and im.n_frames == 4
        assert im.info["loop"] == 0 and im.info["duration"] == 50
        for k, c in enumerate(colors):
            im.seek(k)
            assert np.all(np.asarray(im.convert("RGB")) == np.array(c, np.uint8)), f"frame {k}"


def test_gif_is_downscaled_to_max_width_keeping_aspect(tmp_path):
    p = write_gif(tmp_path / "a.gif", _solid_frames([(10, 20, 30)] * 2, h=120, w=640), max_width=320)
    with Image.open(p) as im:
        assert im.size == (320, 60)


def test_gif_from_linear_float_frames(tmp_path):
    frames = [np.full((6, 8, 3), v, np.float32) for v in (0.0, 0.5, 1.0)]
    p = write_gif(tmp_path / "a.gif", frames)
    with Image.open(p) as im:
        got = []
        for k in range(im.n_frames):
            im.seek(k)
            got.append(int(np.asarray(im.convert("RGB"))[0, 0, 0]))
    assert got == [0, 188, 255]


@pytest.mark.parametrize("kwargs, match", [
    ({"images": []}, "images must hold at least one image"),
    ({"images": [np.zeros((4, 4, 3), np.uint8), np.zeros((4, 5, 3), np.uint8)]}, "same shape"),
    ({"fps": 0}, "fps must be in"),
    ({"images": [np.zeros((4, 4), np.uint8)]}, r"images\[0\] must have shape \(H, W, 3\)"),
])
def test_gif_bad_input(tmp_path, kwargs, match):
    args = {"images": [np.zeros((4, 4, 3), np.uint8)], **kwargs}
    with pytest.raises(ValueError, match=match):
        write_gif(tmp_path / "a.gif", **args)
    assert list(tmp_path.iterdir()) == []


def _distinct_frames(n, h=8, w=8):
    """n black frames with one white pixel, each in another place (Pillow merges identical neighbours)."""
    frames = np.zeros((n, h * w, 3), np.uint8)
    frames[np.arange(n), np.arange(n)] = 255
    return list(frames.reshape(n, h, w, 3))


def test_gif_durations_are_rounded_without_drift(tmp_path, gif_durations):
    """44 fps in 10 ms steps: 20 ms each played 12 % fast; error diffusion keeps every frame within 5 ms."""
    d = 1000.0 * 0.022738422853095  # the frame interval of a 25-samples-per-step walk at 1.3 m/s
    p = write_gif(tmp_path / "a.gif", _distinct_frames(60), durations_ms=[d] * 60)
    got = gif_durations(p)
    assert len(got) == 60 and set(got) == {20, 30} and all(g % 10 == 0 for g in got)
    starts = np.cumsum([0] + got)
    assert np.max(np.abs(starts - d * np.arange(61))) <= 5.0 + 1e-9


def test_gif_fps_is_kept_on_average_and_floored_at_20_ms(tmp_path, gif_durations):
    got = gif_durations(write_gif(tmp_path / "a.gif", _distinct_frames(30), fps=30))
    assert set(got) == {30, 40} and sum(got) == 1000
    assert gif_durations(write_gif(tmp_path / "b.gif", _distinct_frames(5), fps=100)) == [20] * 5


def test_gif_timing_drops_frames_denser_than_50_per_second():
    step, d = gif_timing(np.arange(101) * 0.011369)  # a 50-samples-per-step walk: 88 frames per second
    assert step == 2 and len(d) == 51 and min(d) >= MIN_DELAY_MS
    np.testing.assert_allclose(d, 1000 * 2 * 0.011369)
    step, d = gif_timing(np.arange(101) * 0.02)  # exactly 20 ms apart: all kept
    assert step == 1 and len(d) == 101
    step, d = gif_timing([0.0, 0.005, 0.05, 0.1])  # one close pair forces the step up
    assert step == 2 and d == pytest.approx([50.0, 50.0])


def test_gif_timing_keeps_at_most_max_frames_and_real_time():
    t = np.cumsum(np.r_[0.0, np.linspace(0.03, 0.06, 999)])  # 1000 frames, slowing down
    step, d = gif_timing(t, max_frames=250)
    assert step == 4 and len(d) == 250
    assert sum(d[:-1]) == pytest.approx(1000 * (t[996] - t[0])) and d[-1] == pytest.approx(d[-2])
    assert gif_timing(t, max_frames=250, fps=10) == (4, [100.0] * 250)
    assert gif_timing([1.5]) == (1, [100.0])


@pytest.mark.parametrize("times", [[0.0, 0.0], [0.1, 0.0], [], [0.0, np.nan]])
def test_gif_timing_needs_increasing_times(times):
    with pytest.raises(ValueError, match="times_s must be at least one finite, increasing time"):
        gif_timing(times)


@pytest.mark.parametrize("durations, match", [([50.0], r"one duration >= 20 ms per image \(2\), got 1"),
                                              ([50.0, 10.0], "the shortest 10 ms"),
                                              ([50.0, np.nan], "durations_ms")])
def test_gif_bad_durations(tmp_path, durations, match):
    with pytest.raises(ValueError, match=match):
        write_gif(tmp_path / "a.gif", _distinct_frames(2), durations_ms=durations)
    assert list(tmp_path.iterdir()) == []
