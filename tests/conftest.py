"""Shared test configuration: a derandomized Hypothesis profile, the Mitsuba variant fixture, and the factories
of test motions (as fixtures, so test modules never import one another)."""

from __future__ import annotations

import gc

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from walker import JOINT_GROUPS, PARENTS, SEGMENTS, Motion
from walker.testing import axis_angle_matrices as rodrigues

settings.register_profile(
    "walker", derandomize=True, deadline=None, max_examples=60,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("walker")


# --- rendering tests: Mitsuba's scalar_rgb variant, selected in one place ------------------------------------
@pytest.fixture
def mitsuba_variant():
    """``mitsuba`` with the scalar_rgb variant selected (``mitsuba_scenes.mitsuba.ensure_variant``);
    collects garbage afterwards so old scenes do not linger between render tests (live scenes slow Mitsuba's
    renders down and its reload grows memory,
    https://github.com/mitsuba-renderer/mitsuba3/issues/1890)."""
    from mitsuba_scenes.mitsuba import ensure_variant

    yield ensure_variant()
    gc.collect()


# --- a real walk -----------------------------------------------------------------------------------------------
@pytest.fixture(scope="session")
def short_walk() -> Motion:
    """A short real walk: ``walker.walk(HumanModel(), 1.3 m/s, steps=2)``, 101 frames (50 per step)."""
    import walker

    return walker.walk(walker.HumanModel(), 1.3, steps=2)


# --- a rigid random skeleton (Motion I/O, BVH, plots) ------------------------------------------------------------
#: Cycle duration of the synthetic skeleton's motion, seconds (its meta["cycle_s"]).
CYCLE_S = 1.0


def _topological(parents) -> list[int]:
    order, placed = [], set()
    while len(order) < len(parents):
        for k, p in enumerate(parents):
            if k not in placed and (p == -1 or p in placed):
                order.append(k)
                placed.add(k)
    return order


def _phase_labels(frac: np.ndarray) -> np.ndarray:
    """Leg phase 0..3 at cycle fraction ``frac`` (heel strike at 0, toe off at 0.6)."""
    return np.select([frac < 0.1, frac < 0.5, frac < 0.6], [0, 1, 2], default=3).astype(np.int64)


def _synthetic_motion(n_frames: int = 26, dt: float = 0.04, seed: int = 0, *, parents=PARENTS,
                          segments=SEGMENTS, amplitude_rad: float = 0.6) -> Motion:
    """A Motion on a rigid random skeleton moving sinusoidally; returns it with its true offsets in meta.

    ``meta["offsets_m"]`` holds each joint's offset in its parent's frame (zeros for the root).
    """
    rng = np.random.default_rng(seed)
    S = len(segments)
    t = np.arange(n_frames) * dt
    offsets = rng.uniform(-0.3, 0.3, (S, 3))
    anchors = rng.uniform(-0.2, 0.2, (S, 3))
    semi_axes = rng.uniform(0.03, 0.2, (S, 3))
    axes = rng.normal(size=(S, 3))
    phases = rng.uniform(0, 2 * np.pi, S)
    R = np.empty((n_frames, S, 3, 3))
    p = np.empty((n_frames, S, 3))
    omega = 2 * np.pi / CYCLE_S
    for k in _topological(parents):
        rel = rodrigues(axes[k], amplitude_rad * np.sin(omega * t + phases[k]))
        j = parents[k]
        if j == -1:
            offsets[k] = 0.0
            yaw = rodrigues([0, 0, 1], 0.3 * np.sin(omega * t))
            R[:, k] = yaw @ rel
            p[:, k] = np.stack([1.2 * t, 0.05 * np.sin(omega * t), 0.9 + 0.02 * np.cos(2 * omega * t)], -1)
        else:
            R[:, k] = R[:, j] @ rel
            p[:, k] = p[:, j] + np.einsum("fij,j->fi", R[:, j], offsets[k])
    centers = p - np.einsum("fsij,sj->fsi", R, anchors)
    root = parents.index(-1)
    body = np.tile(np.eye(4), (n_frames, 1, 1))
    body[:, :3, :3] = R[:, root]
    body[:, :3, 3] = p[:, root]
    sizes = {"body": 3, "head": 3}
    joints = {g: np.stack([np.sin(omega * t + 0.5 * i + (np.pi if g.startswith("left") else 0.0))
                           for i in range(sizes.get(g, 6))], axis=-1) for g in JOINT_GROUPS}
    frac = (t / CYCLE_S) % 1.0
    phase = {"right": _phase_labels(frac), "left": _phase_labels((frac + 0.5) % 1.0)}
    contact = {side: phase[side] != 3 for side in phase}
    meta = {"speed_m_s": 1.2, "cycle_s": CYCLE_S, "source": "synthetic", "seed": seed,
            "offsets_m": offsets.tolist(), "flags": [True, False]}
    return Motion(times=t, segments=tuple(segments), centers=centers, semi_axes=semi_axes, rotations=R,
                  joints=joints, body=body, phase=phase, contact=contact, anchors=anchors, meta=meta)



@pytest.fixture
def synthetic_motion():
    """The factory ``synthetic_motion(n_frames=26, dt=0.04, seed=0, *, parents, segments, amplitude_rad)`` of a
    Motion on a rigid random skeleton moving sinusoidally: each segment's joint sits at a constant offset in
    its parent's frame and relative rotations are axis-angle sinusoids (Rodrigues, independent of walker.bvh's
    Euler code), so the anchors and the BVH offsets are exact by construction; ``meta["offsets_m"]`` holds
    the true offsets, ``meta["cycle_s"]`` the cycle (1 s)."""
    return _synthetic_motion


# --- a hand-made figure (rendering) ------------------------------------------------------------------------------
# name: (centre at rest in {B}-like coordinates with the hip midpoint at (0, 0, 0.9) m, semi-axes m)
_REST = {
    "head": ((0.0, 0.0, 1.62), (0.09, 0.075, 0.115)),
    "chest": ((0.02, 0.0, 1.33), (0.11, 0.17, 0.12)),
    "back": ((-0.03, 0.0, 1.28), (0.08, 0.15, 0.16)),
    "waist": ((0.0, 0.0, 1.0), (0.11, 0.16, 0.11)),
    "right_upper_arm": ((0.0, -0.21, 1.28), (0.05, 0.05, 0.15)),
    "right_forearm": ((0.0, -0.21, 1.0), (0.04, 0.04, 0.13)),
    "right_hand": ((0.0, -0.21, 0.8), (0.025, 0.04, 0.08)),
    "left_upper_arm": ((0.0, 0.21, 1.28), (0.05, 0.05, 0.15)),
    "left_forearm": ((0.0, 0.21, 1.0), (0.04, 0.04, 0.13)),
    "left_hand": ((0.0, 0.21, 0.8), (0.025, 0.04, 0.08)),
    "right_thigh": ((0.0, -0.09, 0.7), (0.07, 0.07, 0.21)),
    "right_shank": ((0.0, -0.09, 0.3), (0.05, 0.05, 0.2)),
    "right_foot": ((0.05, -0.09, 0.04), (0.12, 0.045, 0.04)),
    "left_thigh": ((0.0, 0.09, 0.7), (0.07, 0.07, 0.21)),
    "left_shank": ((0.0, 0.09, 0.3), (0.05, 0.05, 0.2)),
    "left_foot": ((0.05, 0.09, 0.04), (0.12, 0.045, 0.04)),
}


def _rot_y(angle: np.ndarray) -> np.ndarray:  # independent of walker._geometry
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros(angle.shape + (3, 3))
    R[..., 0, 0], R[..., 0, 2], R[..., 1, 1], R[..., 2, 0], R[..., 2, 2] = c, s, 1.0, -s, c
    return R


def _rot_z(angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros(angle.shape + (3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 1, 0], R[..., 1, 1], R[..., 2, 2] = c, -s, s, c, 1.0
    return R


def _synthetic_figure(n_frames: int = 8, speed: float = 1.3, heading_rad: float = 0.0) -> Motion:
    """A hand-made Motion: the figure translates along ``heading_rad`` (from +x) and swings its limbs.

    Each limb segment is rotated about its own centre by a swing angle about the body y axis, plus a
    small fixed tilt, so the ellipsoids are genuinely rotated (not axis-aligned).
    """
    t = np.arange(n_frames) / 25.0
    phase = 2 * np.pi * t / 1.1
    c0 = np.array([_REST[n][0] for n in SEGMENTS])
    a = np.array([_REST[n][1] for n in SEGMENTS])
    swing = np.zeros((n_frames, 16))
    sign = {"right": 1.0, "left": -1.0}
    for k, name in enumerate(SEGMENTS):
        side = name.split("_")[0]
        if name.endswith(("thigh", "shank", "foot")):
            swing[:, k] = 0.35 * sign[side] * np.sin(phase)
        elif name.endswith(("arm", "hand")):
            swing[:, k] = -0.25 * sign[side] * np.sin(phase)
    tilt = np.linspace(-0.15, 0.15, 16)
    R_local = _rot_y(swing) @ _rot_z(np.broadcast_to(tilt, (n_frames, 16)))
    R_heading = _rot_z(np.array(heading_rad))
    fwd = R_heading[:, 0]
    origin = speed * t[:, None] * fwd
    origin[:, 2] = 0.9 + 0.02 * np.cos(2 * phase)
    body = np.tile(np.eye(4), (n_frames, 1, 1))
    body[:, :3, :3] = R_heading
    body[:, :3, 3] = origin
    rel = c0 - np.array([0.0, 0.0, 0.9])
    centers = origin[:, None, :] + np.einsum("ij,sj->si", R_heading, rel)[None]
    rotations = R_heading @ R_local
    zeros = {g: np.zeros((n_frames, 6)) for g in ("right_leg", "left_leg", "right_arm", "left_arm")}
    zeros["body"] = np.zeros((n_frames, 3))
    zeros["head"] = np.zeros((n_frames, 3))
    return Motion(times=t, segments=SEGMENTS, centers=centers, semi_axes=a, rotations=rotations, joints=zeros,
                  body=body, phase={"right": np.zeros(n_frames, int), "left": np.zeros(n_frames, int)},
                  contact={"right": np.ones(n_frames, bool), "left": np.ones(n_frames, bool)},
                  meta={"synthetic": True})



@pytest.fixture
def synthetic_figure():
    """The factory ``synthetic_figure(n_frames=8, speed=1.3, heading_rad=0.0)`` of a hand-made Motion: 16
    ellipsoids of a standing figure about 1.75 m tall translating along ``heading_rad`` at ``speed`` m/s, the
    limbs swinging about the body y axis; only the Motion contract matters to the renderer."""
    return _synthetic_figure


def _gif_durations(path) -> list[int]:
    """Each frame's delay (ms) as stored in the GIF file at ``path`` (Pillow)."""
    from PIL import Image

    with Image.open(path) as im:
        out = []
        for k in range(im.n_frames):
            im.seek(k)
            out.append(im.info["duration"])
    return out


@pytest.fixture
def gif_durations():
    """The function reading a GIF's per-frame delays, in ms."""
    return _gif_durations


#: Evaluated in a worker process (``eval`` is a builtin, so it pickles): the minor page faults of rendering
#: ``scene`` twice, after one render to warm up.
_FAULT_PROBE = ("(lambda r: [render(scene) for _ in range(1)] and (lambda before: [render(scene) for _ in range(2)] "
                "and r.getrusage(r.RUSAGE_SELF).ru_minflt - before)(r.getrusage(r.RUSAGE_SELF).ru_minflt))"
                "(__import__('resource'))")


def _render_page_faults(submit, scene) -> int:
    """The page faults of two Mitsuba renders of ``scene`` in the worker behind ``submit`` (an executor's
    ``submit``, or ``functools.partial(client.submit, pure=False)``), once its heap has settled: the fewest of
    probes 2-4 in a row."""
    from mitsuba_scenes.mitsuba import render_frame

    return min([submit(eval, _FAULT_PROBE, {"render": render_frame, "scene": scene}).result() for _ in range(4)][1:])


@pytest.fixture
def render_page_faults():
    """The function ``render_page_faults(submit, scene)``: minor page faults of two renders in a worker."""
    return _render_page_faults
