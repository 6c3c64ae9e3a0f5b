"""Plots of a walk: joint-angle profiles over a gait cycle, in the spirit of the paper's Figures 9 (legs) and
10 (arms), and the clinical gait report (``walker.clinical``) against adult norms.

matplotlib is an optional extra (``pip install "walker[plot]"``); it is imported only when a plot is made,
and only through its object-oriented API with the Agg canvas (no display, no pyplot global state).
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from . import clinical
from .dual_elbow import DualElbowChain
from .elbow import ElbowChain
from .files import check_target, write_atomic
from .motion import Motion, require_motion
from .validation import check_bool, check_int, check_range

__all__ = ["formats", "gait_cycle_frames", "joint_profiles", "plot_joint_profiles", "plot_clinical"]

_LIMB_TITLES = {"leg": "Legs (cf. Fig. 9)", "arm": "Arms (cf. Fig. 10)"}
#: Offsets c of the left/right mirror map q_right = c - q_left (paper Figs. 5b, 7b: same motion, opposite signs).
_MIRROR_OFFSETS = {"leg": DualElbowChain.mirror_offsets, "arm": ElbowChain.mirror_offsets}
_HEEL_STRIKE = 0
_SWING = 3


def _heel_strikes(phase: np.ndarray) -> np.ndarray:
    """Frame indices where the phase label turns to heel strike (0); frame 0 counts if it is labelled 0."""
    phase = np.asarray(phase)
    starts = np.flatnonzero((phase[1:] == _HEEL_STRIKE) & (phase[:-1] != _HEEL_STRIKE)) + 1
    return np.concatenate([[0], starts]) if len(phase) and phase[0] == _HEEL_STRIKE else starts


def gait_cycle_frames(motion: Motion, side: str = "right") -> tuple[int, int]:
    """First complete gait cycle of ``side``: frames (i0, i1) of two successive heel strikes, i1 inclusive.

    Heel strikes are read from ``motion.phase[side]`` (label 0, ``walker.gait.PHASES``). Without two of them,
    the cycle starts at the first heel strike (or frame 0) and lasts ``motion.meta["cycle_s"]`` seconds,
    ending at the nearest frame.

    Raises
    ------
    ValueError
        ``side`` unknown, or the motion holds no complete cycle by either rule.
    """
    if side not in ("right", "left"):
        raise ValueError(f"side must be 'right' or 'left', got {side!r}")
    times = np.asarray(motion.times, dtype=np.float64)
    strikes = _heel_strikes(motion.phase[side]) if side in motion.phase else np.array([], dtype=int)
    if len(strikes) >= 2:
        return int(strikes[0]), int(strikes[1])
    cycle_s = motion.meta.get("cycle_s")
    if cycle_s is None:
        raise ValueError(f"motion has fewer than two {side} heel strikes in motion.phase[{side!r}] and no "
                         "meta['cycle_s']: no gait cycle to plot (use cycle=False to plot over time)")
    cycle_s = check_range(cycle_s, 0.0, np.inf, "motion.meta['cycle_s']", unit="s", lo_open=True, hi_open=True)
    i0 = int(strikes[0]) if len(strikes) else 0
    t1 = times[i0] + cycle_s
    if t1 > times[-1] + 1e-9 * max(1.0, cycle_s):
        raise ValueError(f"motion spans {times[-1] - times[i0]:.4g} s from its first {side} heel strike, less "
                         f"than one gait cycle (meta['cycle_s'] = {cycle_s:.4g} s); use cycle=False")
    return i0, int(np.argmin(np.abs(times - t1)))


def _unwrap_deg(q_rad: np.ndarray, near_deg: np.ndarray | None = None) -> np.ndarray:
    """Degrees, continuous over frames (no +-180 jumps), shifted by whole turns so that the mean is in
    (-180, 180], or within 180 of ``near_deg`` (per column) when given."""
    deg = np.degrees(np.unwrap(q_rad, axis=0))
    ref = 0.0 if near_deg is None else near_deg
    return deg - 360.0 * np.round((deg.mean(axis=0) - ref) / 360.0)


def joint_profiles(motion: Motion, limb: str, *, cycle: bool = True,
                   mirror_left: bool = True) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The data behind one column of the plot: x (% of the right gait cycle, or seconds) and, for
    ``"right"``/``"left"``, the (N, 6) joint angles of that ``limb`` (``"leg"`` or ``"arm"``) in degrees.

    With ``mirror_left`` the left limb is shown in the right limb's convention, c - q (the chains'
    ``mirror_offsets``: legs c = (180, 0, 180, 0, 180, 180) deg, arms (180, 180, 0, 180, 0, 180) deg), so
    in symmetric walking the two curves coincide up to half a cycle; without it, the raw left joint values.

    Raises
    ------
    ValueError
        Unknown limb, missing joint group, or no gait cycle (see :func:`gait_cycle_frames`).
    """
    require_motion(motion)
    check_bool(cycle, "cycle")
    check_bool(mirror_left, "mirror_left")
    if not isinstance(limb, str) or limb not in _LIMB_TITLES:
        raise ValueError(f"limb must be one of {', '.join(_LIMB_TITLES)}, got {limb!r}")
    times = np.asarray(motion.times, dtype=np.float64)
    if cycle:
        i0, i1 = gait_cycle_frames(motion, "right")
        x = (times[i0:i1 + 1] - times[i0]) / (times[i1] - times[i0]) * 100.0
    else:
        i0, i1 = 0, len(times) - 1
        x = times.copy()
    raw = {}
    for side in ("right", "left"):
        key = f"{side}_{limb}"
        if key not in motion.joints:
            raise ValueError(f"motion.joints must hold {key!r} to plot the {limb} profiles")
        raw[side] = np.asarray(motion.joints[key], dtype=np.float64)
    right = _unwrap_deg(raw["right"])
    if mirror_left:
        left = _unwrap_deg(_MIRROR_OFFSETS[limb] - raw["left"], near_deg=right.mean(axis=0))
    else:
        left = _unwrap_deg(raw["left"])
    return x, {"right": right[i0:i1 + 1], "left": left[i0:i1 + 1]}


def plot_joint_profiles(motion: Motion, path=None, *, cycle: bool = True, limbs: Sequence[str] = ("leg", "arm"),
                        mirror_left: bool = True, overwrite: bool = False, dpi: int = 100,
                        figsize: tuple[float, float] | None = None):
    """Joint angles θ1..θ6 of the legs and arms, right (solid) and left (dashed), in degrees.

    Parameters
    ----------
    motion : a walk (``walker.walk``) or any Motion with ``joints["right_leg"]`` etc., radians.
    path : optional output file; the format follows the suffix (any of :func:`formats`: ``.png``, ``.pdf``, ``.svg``, ``.jpg``, ...), written
        atomically.
    cycle : True: one gait cycle, x in % from a right heel strike to the next (:func:`gait_cycle_frames`);
        vertical lines mark each foot's toe off. False: the whole motion, x in seconds.
    limbs : columns, from ``"leg"`` and ``"arm"``.
    mirror_left : show the left limb in the right limb's convention, c - θ (see :func:`joint_profiles`).
    overwrite : replace an existing ``path``.
    dpi, figsize : raster resolution and figure size in inches (default 4.5 wide per column, 11 tall).

    Returns
    -------
    matplotlib.figure.Figure (6 rows × len(limbs) axes), drawn on an Agg canvas.

    Raises
    ------
    ImportError
        matplotlib is missing (install the ``walker[plot]`` extra).
    ValueError
        Bad ``limbs``, ``path`` suffix, ``dpi``; no gait cycle in the motion.
    FileExistsError
        ``path`` exists and ``overwrite`` is False.
    """
    require_motion(motion)
    if isinstance(limbs, str) or not hasattr(limbs, "__iter__"):
        raise ValueError(f"limbs must be distinct names from {', '.join(_LIMB_TITLES)}, got {limbs!r}")
    limbs = tuple(limbs)
    if not limbs or any(limb not in _LIMB_TITLES for limb in limbs) or len(set(limbs)) != len(limbs):
        raise ValueError(f"limbs must be distinct names from {', '.join(_LIMB_TITLES)}, got {limbs!r}")
    path, fmt, dpi, Figure, FigureCanvasAgg = _prepare(path, overwrite, dpi)
    columns = [joint_profiles(motion, limb, cycle=cycle, mirror_left=mirror_left) for limb in limbs]
    fig = Figure(figsize=_figsize(figsize, (4.5 * len(limbs), 11.0)), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(6, len(limbs), sharex=True, squeeze=False)
    toe_off = _toe_offs(motion) if cycle else {}
    for c, (limb, (x, q)) in enumerate(zip(limbs, columns)):
        _draw_column(axes[:, c], _LIMB_TITLES[limb], x, q, toe_off, mirror_left, cycle)
    axes[0, 0].legend(loc="best", fontsize="small")
    speed = motion.meta.get("speed_m_s")
    fig.suptitle("Joint-angle profiles" + (f", {float(speed):.2f} m/s" if speed is not None else "")
                 + ("; grey lines: toe off" if toe_off else ""))
    if path is not None:
        write_atomic(path, lambda f: fig.savefig(f, format=fmt, dpi=dpi), overwrite=overwrite)
    return fig


def _figsize(figsize, default: tuple[float, float]) -> tuple[float, float]:
    """``figsize`` (width, height) in inches, each in (0, 200]; ``default`` for None."""
    if figsize is None:
        return default
    if isinstance(figsize, (str, bytes)) or not hasattr(figsize, "__len__") or len(figsize) != 2:
        raise ValueError(f"figsize must be (width, height) in inches, got {figsize!r}")
    return tuple(check_range(v, 0.0, 200.0, "figsize", unit="inches", lo_open=True) for v in figsize)


def _matplotlib():
    """(Figure, FigureCanvasAgg) of matplotlib, or ImportError naming the optional extra."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as exc:
        raise ImportError('walker.plot needs matplotlib, an optional extra: pip install "walker[plot]"') from exc
    return Figure, FigureCanvasAgg


def formats() -> dict[str, str]:
    """The file formats the plots can be written in: suffix without the dot -> description (every format
    matplotlib's Agg canvas writes: png, pdf, svg, jpg, tif, webp, eps, ...)."""
    Figure, FigureCanvasAgg = _matplotlib()
    return dict(FigureCanvasAgg(Figure()).get_supported_filetypes())


def _prepare(path, overwrite: bool, dpi: int):
    """(path or None, matplotlib format, dpi, Figure, FigureCanvasAgg), checked before anything is drawn."""
    Figure, FigureCanvasAgg = _matplotlib()
    fmt = None
    if path is not None:
        path = Path(path)
        fmt = path.suffix.lower().lstrip(".")
        known = formats()
        if fmt not in known:
            raise ValueError(f"path must end in a format matplotlib writes ({', '.join('.' + k for k in known)}), "
                             f"got {str(path)!r}")
        check_target(path, overwrite)
    dpi = check_int(dpi, 10, "dpi", hi=1200)
    return path, fmt, dpi, Figure, FigureCanvasAgg


def _toe_offs(motion: Motion) -> dict[str, int]:
    """Per side, the frame (from the cycle's start) of its toe off in the first right gait cycle."""
    i0, i1 = gait_cycle_frames(motion, "right")
    out = {}
    for side in ("right", "left"):
        if side in motion.phase:
            swing = np.flatnonzero(np.asarray(motion.phase[side])[i0:i1 + 1] == _SWING)
            if len(swing):
                out[side] = swing[0]
    return out


def _draw_column(axes, title: str, x, q, toe_off, mirror_left: bool, cycle: bool) -> None:
    """One limb's six joint panels: right solid, left dashed, toe offs as grey lines."""
    axes[0].set_title(title)
    for j, ax in enumerate(axes):
        ax.plot(x, q["right"][:, j], "-", color="tab:red", label="right")
        ax.plot(x, q["left"][:, j], "--", color="tab:blue",
                label="left, mirrored (c − θ)" if mirror_left else "left")
        for side, style in (("right", "-"), ("left", "--")):
            if side in toe_off:
                ax.axvline(x[toe_off[side]], color="0.6", lw=0.8, ls=style)
        both = np.concatenate([q["right"][:, j], q["left"][:, j]])
        mid = 0.5 * (both.max() + both.min())
        if both.max() - both.min() < 2.0:  # a constant joint: show +-1 deg, not rounding noise
            ax.set_ylim(mid - 1.0, mid + 1.0)
        ax.set_ylabel(rf"$\theta_{j + 1}$ (deg)")
        ax.grid(True, lw=0.3)
    axes[-1].set_xlabel("% gait cycle (right heel strike = 0)" if cycle else "time (s)")
    if cycle:
        axes[-1].set_xlim(0.0, 100.0)


#: Panel titles of the clinical report, in ``clinical.PANELS`` order.
_PANEL_TITLES = {"pelvic_tilt": "Pelvic tilt (ant +)", "pelvic_obliquity": "Pelvic obliquity (up +)",
                 "pelvic_rotation": "Pelvic rotation (int +)", "hip_flexion": "Hip flexion",
                 "hip_adduction": "Hip adduction", "hip_rotation": "Hip rotation (int +)",
                 "knee_flexion": "Knee flexion", "ankle_dorsiflexion": "Ankle dorsiflexion",
                 "foot_progression": "Foot progression (int +)"}
_NORM_SOURCE = ("Boxes and bars: adult norms at self-selected speed (Perry & Burnfield 2010; Winter 2009; "
                "Kadaba et al. 1990). Bands: mean +- SD over the cycles.")


def plot_clinical(motion: Motion, path=None, *, skip: tuple[int, int] = (0, 0), overwrite: bool = False,
                  dpi: int = 100, figsize: tuple[float, float] | None = None):
    """The nine standard panels of a gait report (``clinical.PANELS``), both sides' mean and SD over their
    cycles (% of the gait cycle from heel strike), against the adult normative features of
    ``clinical.NORMS``: a box spans a feature's value and timing ranges, a bar its value range at its
    event; vertical lines mark each side's mean toe off.

    Parameters
    ----------
    motion : a ``walker.Motion`` (a walk).
    path : optional output file (any suffix of :func:`formats`: .png, .pdf, .svg, .jpg, ...), written atomically.
    skip : cycles left out at the start and the end (``clinical.cycles``).
    overwrite, dpi, figsize : as :func:`plot_joint_profiles` (default 12 x 10 inches).

    Returns
    -------
    matplotlib.figure.Figure (3 x 3 axes) on an Agg canvas.

    Raises
    ------
    ImportError, ValueError, FileExistsError as :func:`plot_joint_profiles`; ValueError if a side has no
    complete gait cycle.
    """
    require_motion(motion)
    path, fmt, dpi, Figure, FigureCanvasAgg = _prepare(path, overwrite, dpi)
    angles = clinical.angles(motion)
    stats = {side: clinical.cycles(motion, side, clinical=angles, skip=skip) for side in ("right", "left")}
    fig = Figure(figsize=_figsize(figsize, (12.0, 10.0)), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 3, sharex=True)
    for ax, name in zip(axes.ravel(), clinical.PANELS):
        _norm_marks(ax, name, stats["right"].toe_off_percent)
        for side, color in (("right", "tab:red"), ("left", "tab:blue")):
            st = stats[side]
            ax.fill_between(st.percent, st.mean[name] - st.sd[name], st.mean[name] + st.sd[name], color=color,
                            alpha=0.2, lw=0)
            ax.plot(st.percent, st.mean[name], color=color, label=f"{side} ({st.n_cycles} cycles)")
            ax.axvline(st.toe_off_percent, color=color, lw=0.6, ls=":")
        ax.set_title(_PANEL_TITLES[name], fontsize="medium")
        ax.set_xlim(0.0, 100.0)
        ax.grid(True, lw=0.3)
    for ax in axes[:, 0]:
        ax.set_ylabel("degrees")
    for ax in axes[-1]:
        ax.set_xlabel("% gait cycle (heel strike = 0)")
    axes[0, 0].legend(loc="best", fontsize="small")
    speed = motion.meta.get("speed_m_s")
    fig.suptitle("Clinical gait angles" + (f", {float(speed):.2f} m/s" if speed is not None else ""))
    fig.supxlabel(_NORM_SOURCE, fontsize="small")
    if path is not None:
        write_atomic(path, lambda f: fig.savefig(f, format=fmt, dpi=dpi), overwrite=overwrite)
    return fig


def _norm_marks(ax, name: str, toe_off_percent: float) -> None:
    """Draw the normative features of one angle: boxes for timed extrema, bars for values at an event."""
    from matplotlib.patches import Rectangle

    for f in clinical.NORMS:
        if f.angle != name:
            continue
        lo, hi = f.value
        if f.timing is not None:
            ax.add_patch(Rectangle((f.timing[0], lo), f.timing[1] - f.timing[0], hi - lo, fc="0.85", ec="0.5",
                                   lw=0.6, zorder=0))
        elif f.kind == "at":
            x = toe_off_percent if f.window is None else f.window[0]
            ax.plot([x, x], [lo, hi], color="0.4", lw=3, alpha=0.6, zorder=0, solid_capstyle="butt")
        elif f.kind == "stance_mean":
            ax.add_patch(Rectangle((0.0, lo), toe_off_percent, hi - lo, fc="0.9", ec="0.6", lw=0.6, zorder=0))
