"""Previews for people to look at: sRGB tone mapping, PNG stills and animated GIFs (Pillow), written atomically.

The renders are linear radiance; previews clip to [0, 1] after an exposure scale and
apply the sRGB transfer function (IEC 61966-2-1).
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from walker.validation import check_range

from walker.files import write_atomic

__all__ = ["to_srgb8", "write_png", "write_gif"]


def to_srgb8(rgb, exposure: float = 1.0) -> np.ndarray:
    """Tone map linear radiance to 8-bit sRGB.

    Parameters
    ----------
    rgb : (..., H, W, 3) linear RGB; NaN counts as 0.
    exposure : multiplier applied before clipping to [0, 1], > 0.

    Returns
    -------
    (..., H, W, 3) uint8 sRGB-encoded values.
    """
    exposure = check_range(exposure, 0.0, np.inf, "exposure", lo_open=True, hi_open=True)
    a = np.asarray(rgb, dtype=np.float32)  # float32 is ample for 8 bits and ~8x faster than float64 here
    if a.ndim < 3 or a.shape[-1] != 3:
        raise ValueError(f"rgb must have shape (..., H, W, 3), got {a.shape}")
    x = np.clip(np.nan_to_num(a * np.float32(exposure), nan=0.0, posinf=1.0, neginf=0.0), 0.0, 1.0)
    srgb = np.where(x <= np.float32(0.0031308), np.float32(12.92) * x,
                    np.float32(1.055) * np.power(x, np.float32(1.0 / 2.4)) - np.float32(0.055))
    return np.round(srgb * np.float32(255.0)).astype(np.uint8)


def _as_uint8(image, name: str) -> np.ndarray:
    a = np.asarray(image)
    if a.ndim != 3 or a.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (H, W, 3), got {a.shape}")
    return np.ascontiguousarray(a if a.dtype == np.uint8 else to_srgb8(a))


def write_png(path, image, *, overwrite: bool = False) -> Path:
    """Write an (H, W, 3) image as PNG; float input is linear radiance and gets ``to_srgb8``, uint8 is kept.

    Raises FileExistsError unless ``overwrite`` when ``path`` exists.
    """
    from PIL import Image

    img = Image.fromarray(_as_uint8(image, "image"), mode="RGB")
    return write_atomic(path, lambda f: img.save(f, format="PNG"), overwrite=overwrite)


def write_gif(path, images: Sequence, *, fps: float = 25.0, max_width: int | None = 320,
              overwrite: bool = False) -> Path:
    """Write an animated, looping GIF of a sequence of (H, W, 3) images (float = linear, or uint8).

    Parameters
    ----------
    images : at least one image, all the same size.
    fps : frames per second, in (0, 100]; GIF stores delays in 10 ms steps.
    max_width : downscale (keeping the aspect) when wider than this many pixels; None keeps the size.
    """
    from PIL import Image

    fps = check_range(fps, 0.0, 100.0, "fps", lo_open=True)
    if len(images) < 1:
        raise ValueError("images must hold at least one image, got 0")
    frames = [_as_uint8(im, f"images[{k}]") for k, im in enumerate(images)]
    if any(f.shape != frames[0].shape for f in frames):
        raise ValueError("images must all have the same shape")
    h, w = frames[0].shape[:2]
    size = None
    if max_width is not None and w > max_width:
        size = (int(max_width), max(1, round(h * max_width / w)))
    rgb = [Image.fromarray(f, mode="RGB") for f in frames]
    if size is not None:
        rgb = [im.resize(size, Image.Resampling.BILINEAR) for im in rgb]
    # One palette for the whole animation, from a few frames stacked: per-frame median cut costs ~100x more.
    picks = sorted({0, len(rgb) // 3, (2 * len(rgb)) // 3, len(rgb) - 1})
    sample = np.concatenate([np.asarray(rgb[k]) for k in picks], axis=0)
    palette = Image.fromarray(sample, mode="RGB").quantize(colors=255, method=Image.Quantize.MEDIANCUT)
    pil = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in rgb]
    duration_ms = max(10, int(round(1000.0 / fps / 10.0)) * 10)

    def save(f):
        pil[0].save(f, format="GIF", save_all=True, append_images=pil[1:], duration=duration_ms, loop=0,
                    optimize=False)

    return write_atomic(path, save, overwrite=overwrite)
