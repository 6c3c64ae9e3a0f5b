"""Previews for people to look at: sRGB tone mapping, PNG stills and animated GIFs (Pillow), written atomically.

The renders are linear radiance; previews clip to [0, 1] after an exposure scale and
apply the sRGB transfer function (IEC 61966-2-1). GIF animations play in real time: :func:`gif_timing` picks
the frames and their durations from the frames' times, :func:`write_gif` rounds them to GIF's 10 ms steps
without drifting.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Sequence

import numpy as np

from walker.validation import check_range

from walker.files import write_atomic

__all__ = ["to_srgb8", "thumbnail", "write_png", "write_gif", "gif_timing", "MIN_DELAY_MS"]

#: The shortest GIF frame delay that viewers play as written: browsers show a delay of 0 or 10 ms for 100 ms
#: (Firefox image/FrameTimeout.h: 0-10 ms becomes 100 ms; WebKit's and Chromium's
#: ImageSource::frameDurationAtIndex: under 11 ms becomes 100 ms, "We follow Firefox's behavior").
MIN_DELAY_MS = 20


def to_srgb8(rgb, exposure: float = 1.0) -> np.ndarray:
    """Tone map linear radiance to 8-bit sRGB.

    Parameters
    ----------
    rgb : (..., H, W, 3) linear RGB; NaN counts as 0. Float16 input at exposure 1 is looked up in a table of
        all 65,536 half values (the same result, ~10x faster).
    exposure : multiplier applied before clipping to [0, 1], > 0.

    Returns
    -------
    (..., H, W, 3) uint8 sRGB-encoded values.
    """
    exposure = check_range(exposure, 0.0, np.inf, "exposure", lo_open=True, hi_open=True)
    a = np.asarray(rgb)
    if a.ndim < 3 or a.shape[-1] != 3:
        raise ValueError(f"rgb must have shape (..., H, W, 3), got {a.shape}")
    if a.dtype == np.float16 and exposure == 1.0:
        return np.take(_half_to_srgb8(), a.view(np.uint16))
    return _srgb8(np.asarray(a, dtype=np.float32) * np.float32(exposure))  # float32: ample for 8 bits, ~8x faster


def _srgb8(x: np.ndarray) -> np.ndarray:
    """The sRGB transfer function (IEC 61966-2-1) of float32 linear values, clipped to [0, 1], as uint8."""
    x = np.clip(np.nan_to_num(x, nan=0.0, posinf=1.0, neginf=0.0), 0.0, 1.0)
    srgb = np.where(x <= np.float32(0.0031308), np.float32(12.92) * x,
                    np.float32(1.055) * np.power(x, np.float32(1.0 / 2.4)) - np.float32(0.055))
    return np.round(srgb * np.float32(255.0)).astype(np.uint8)


@functools.cache
def _half_to_srgb8() -> np.ndarray:
    """``_srgb8`` of every float16 value, indexed by its bit pattern (65,536 bytes, read-only)."""
    table = _srgb8(_half_to_float32())
    table.flags.writeable = False
    return table


@functools.cache
def _half_to_float32() -> np.ndarray:
    """Every float16 value as float32, indexed by its bit pattern (256 KiB, read-only)."""
    table = np.arange(1 << 16, dtype=np.uint16).view(np.float16).astype(np.float32)
    table.flags.writeable = False
    return table


def thumbnail(rgb, factor: int) -> np.ndarray:
    """An 8-bit sRGB thumbnail of a linear image: the mean of each ``factor`` x ``factor`` pixel block (the
    ragged edge cropped), summed in float32 and rounded to float16, then :func:`to_srgb8`.

    ``rgb`` is (H, W, 3) or (H, W, 4) (the 4th channel is ignored), any float type; the result is
    (H // factor, W // factor, 3) uint8 and depends only on the values, not on the array's type or layout (a
    frame and its EXR read back give the same thumbnail). Rounding to float16 changes a pixel by at most one
    level against the float32 mean and lets :func:`to_srgb8` look the values up instead of computing them.
    """
    a = np.asarray(rgb)
    if a.ndim != 3 or a.shape[-1] not in (3, 4):
        raise ValueError(f"rgb must have shape (H, W, 3) or (H, W, 4), got {a.shape}")
    if a.dtype.kind != "f":
        raise ValueError(f"rgb must be a float array (linear radiance), got {a.dtype}")
    if isinstance(factor, bool) or not isinstance(factor, (int, np.integer)) or factor < 1:
        raise ValueError(f"factor must be an integer >= 1, got {factor!r}")
    f = int(factor)
    h, w = a.shape[0] // f, a.shape[1] // f
    if h == 0 or w == 0:
        raise ValueError(f"factor {f} is larger than the image ({a.shape[1]}x{a.shape[0]} pixels)")
    a = a[:h * f, :w * f]
    if a.dtype == np.float16:  # exactly as astype(np.float32), 2x faster
        a = np.take(_half_to_float32(), a.view(np.uint16))
    rows = a[0::f].astype(np.float32)  # whole rows (all channels: contiguous) first, then pixel pairs
    for dy in range(1, f):
        rows += a[dy::f]
    rows = rows.reshape(h, w, f, a.shape[-1])
    acc = rows[:, :, 0, :3].copy()
    for dx in range(1, f):
        acc += rows[:, :, dx, :3]
    if f > 1:
        acc *= np.float32(1.0 / (f * f))
    with np.errstate(over="ignore"):  # beyond 65504: inf, which maps to 255 as any value above 1 does
        return to_srgb8(acc.astype(np.float16))


def _as_uint8(image, name: str, channels: tuple[int, ...] = (3,)) -> np.ndarray:
    a = np.asarray(image)
    if a.ndim != 3 or a.shape[-1] not in channels:
        raise ValueError(f"{name} must have shape (H, W, {' or '.join(map(str, channels))}), got {a.shape}")
    if a.dtype == np.uint8:
        return np.ascontiguousarray(a)
    if a.shape[-1] == 3:
        return to_srgb8(a)
    alpha = np.clip(a[..., 3:].astype(np.float32), 0.0, 1.0)
    # EXR colour is premultiplied by alpha, PNG's is not: divide where a pixel is partly covered
    straight = np.where(alpha > 0, a[..., :3] / np.maximum(alpha, np.float32(1e-12)), 0.0)
    a8 = np.round(alpha * np.float32(255.0)).astype(np.uint8)
    return np.ascontiguousarray(np.concatenate([to_srgb8(straight), a8], axis=-1))


def write_png(path, image, *, overwrite: bool = False, durable: bool = True) -> Path:
    """Write an (H, W, 3) or (H, W, 4) image as an 8-bit sRGB PNG (RGB or RGBA): float input is linear
    radiance (premultiplied by its alpha, as in the EXR frames) and gets ``to_srgb8``; uint8 is kept.

    Raises FileExistsError unless ``overwrite`` when ``path`` exists. ``durable``: as ``walker.files.write_atomic``.
    """
    from PIL import Image

    pixels = _as_uint8(image, "image", (3, 4))
    img = Image.fromarray(pixels, mode="RGBA" if pixels.shape[-1] == 4 else "RGB")
    return write_atomic(path, lambda f: img.save(f, format="PNG"), overwrite=overwrite, durable=durable)


def gif_timing(times_s, *, max_frames: int | None = None, fps: float | None = None) -> tuple[int, list[float]]:
    """Which frames of a sequence go into a GIF and how long each shows, for playback in real time.

    Parameters
    ----------
    times_s : (N,) increasing times of the sequence's frames, seconds.
    max_frames : most frames in the GIF; None = no limit.
    fps : instead of the times, a given GIF frame rate: every GIF frame shows 1000 / fps ms (at least
        :data:`MIN_DELAY_MS`, so above 50 fps it plays at 50).

    Returns
    -------
    (step, durations_ms): the GIF holds frames 0, step, 2 step, ... of the sequence, frame k showing for
    durations_ms[k] = the time to the next one (the last: as long as the one before it). step is the smallest
    that keeps at most ``max_frames`` frames and, from the times, every duration >= :data:`MIN_DELAY_MS`:
    frames denser than 50 per second are dropped rather than shown too long.
    """
    t = np.asarray(times_s, dtype=np.float64).reshape(-1)
    n = len(t)
    if n < 1 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ValueError(f"times_s must be at least one finite, increasing time, got {n} values")
    step = 1 if max_frames is None else max(1, -(-n // int(max_frames)))
    if fps is not None:
        fps = check_range(fps, 0.0, np.inf, "fps", lo_open=True)
        return step, [max(float(MIN_DELAY_MS), 1000.0 / fps)] * len(range(0, n, step))
    while len(t[::step]) > 1 and 1000.0 * np.diff(t[::step]).min() < MIN_DELAY_MS - 1e-6:
        step += 1
    d = (1000.0 * np.diff(t[::step])).tolist()
    return step, d + [d[-1] if d else 100.0]


def _delays_ms(durations_ms) -> list[int]:
    """Durations rounded to GIF's 10 ms steps with error diffusion: frame k starts at the sum of the durations
    before it rounded to 10 ms (so within 5 ms of it, and the total too). Durations of at least 20 ms give
    delays of at least 20 ms (exactly so, also where float rounding of the sums would say otherwise)."""
    ends_cs = np.floor(np.cumsum(np.r_[0.0, np.asarray(durations_ms, dtype=np.float64)]) / 10.0 + 0.5)
    two_k = 2 * np.arange(len(ends_cs))
    ends_cs = np.maximum.accumulate(ends_cs - two_k) + two_k
    return (10 * np.diff(ends_cs).astype(np.int64)).tolist()


def write_gif(path, images: Sequence, *, fps: float = 25.0, durations_ms: Sequence[float] | None = None,
              max_width: int | None = 320, overwrite: bool = False) -> Path:
    """Write an animated, looping GIF of a sequence of (H, W, 3) images (float = linear, or uint8).

    Parameters
    ----------
    images : at least one image, all the same size.
    fps : frames per second, in (0, 100], unless ``durations_ms`` is given; above 50 it plays at 50 (every
        frame shows at least :data:`MIN_DELAY_MS`).
    durations_ms : how long each image shows, ms (one per image, each >= :data:`MIN_DELAY_MS`), e.g. from
        :func:`gif_timing`. GIF stores delays in 10 ms steps; they are rounded with error diffusion, so each
        frame starts within 5 ms of the sum of the durations before it and the total is off by at most 5 ms.
    max_width : downscale (keeping the aspect) when wider than this many pixels; None keeps the size.
    """
    from PIL import Image

    fps = check_range(fps, 0.0, 100.0, "fps", lo_open=True)
    if len(images) < 1:
        raise ValueError("images must hold at least one image, got 0")
    if durations_ms is None:
        durations_ms = [max(float(MIN_DELAY_MS), 1000.0 / fps)] * len(images)
    durations = np.asarray(durations_ms, dtype=np.float64)
    if durations.shape != (len(images),) or not np.all(durations >= MIN_DELAY_MS - 1e-6):
        shortest = f", the shortest {durations.min():g} ms" if durations.size else ""
        raise ValueError(f"durations_ms must hold one duration >= {MIN_DELAY_MS} ms per image ({len(images)}), "
                         f"got {durations.size}{shortest}")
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
    delays = _delays_ms(durations)

    def save(f):
        pil[0].save(f, format="GIF", save_all=True, append_images=pil[1:], duration=delays, loop=0,
                    optimize=False)

    return write_atomic(path, save, overwrite=overwrite)
