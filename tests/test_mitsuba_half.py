"""mitsuba.to_half and render_frame(half=True): float16 through Mitsuba's Bitmap, bit for bit as numpy's cast."""

from __future__ import annotations

import numpy as np
import pytest

from mitsuba_scenes.mitsuba import render_frame, to_half
from mitsuba_scenes.scene import describe


def test_to_half_rounds_every_kind_of_float32_as_numpy():
    """A sample of float32 bit patterns spread over the whole range (every 4099th, plus the edges of float16's
    range and its rounding ties): zeros, subnormals, ties to even, overflow to inf, NaN, negatives."""
    bits = np.arange(0, 1 << 32, 4099, dtype=np.uint64).astype(np.uint32)
    edges = np.array([65504.0, 65519.99, 65520.0, 1e30, 6.1e-5, 5.96e-8, 2.98e-8, 2.9e-8, 1.0 + 2 ** -11,
                      1.0 + 3 * 2 ** -11, np.inf, np.nan], dtype=np.float32)
    x = np.concatenate([bits.view(np.float32), edges, -edges])
    x = x[: x.size // 4 * 4].reshape(-1, 1, 4)
    with np.errstate(over="ignore"):
        want = x.astype(np.float16)
    got = to_half(x)
    assert got.dtype == np.float16 and got.shape == x.shape
    nan = np.isnan(want)
    assert np.array_equal(np.isnan(got), nan)
    assert np.array_equal(got.view(np.uint16)[~nan], want.view(np.uint16)[~nan])
    rgb = np.ascontiguousarray(x[:, :, :3].reshape(1, -1, 3))  # 3 channels too
    with np.errstate(over="ignore"):
        want3 = rgb.astype(np.float16)
    got3, nan3 = to_half(rgb), np.isnan(want3)
    assert np.array_equal(np.isnan(got3), nan3) and np.array_equal(got3.view(np.uint16)[~nan3],
                                                                    want3.view(np.uint16)[~nan3])

def test_render_frame_half_is_the_float32_frame_rounded(short_walk):
    scene = describe(short_walk, 2, "45", 24, 18)
    for alpha in (False, True):
        full = render_frame(scene, alpha=alpha)
        half = render_frame(scene, alpha=alpha, half=True)
        assert half.dtype == np.float16 and half.shape == full.shape
        assert np.array_equal(half.view(np.uint16), full.astype(np.float16).view(np.uint16))


@pytest.mark.parametrize("shape", [(4, 4), (4, 4, 2), (4, 4, 5), (2, 4, 4, 3)])
def test_to_half_bad_shape(shape):
    with pytest.raises(ValueError, match=r"image must have shape \(H, W, 3\) or \(H, W, 4\)"):
        to_half(np.zeros(shape, dtype=np.float32))


@pytest.mark.parametrize("dtype", [np.float64, np.float16, np.int32, np.dtype(">f4")])
def test_to_half_takes_float32_only(dtype):
    """float64 would be rounded twice (to float32 in the Bitmap, then to float16): refused, as other types."""
    with pytest.raises(ValueError, match="image must be float32"):
        to_half(np.zeros((2, 3, 4), dtype=dtype))


def test_render_frame_half_must_be_a_bool(short_walk):
    with pytest.raises(ValueError, match="half"):
        render_frame(describe(short_walk, 0, "45", 8, 6), half="yes")
