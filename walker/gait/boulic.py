"""Boulic, Magnenat-Thalmann & Thalmann (1990): the global walking laws, as functions of the normalised speed.

The laws are those of R. Boulic, N. Magnenat-Thalmann and D. Thalmann, "A global human walking model with
real-time kinematic personification", The Visual Computer 6:344-358 (1990), as transcribed by V.C. Chen,
*The Micro-Doppler Effect in Radar* (Artech House, 2011), with three slips of that transcription fixed: the
lateral and fore/aft amplitudes join continuously at rv = 0.5 (the transcription flips their sign there),
regime c uses rv - 1.3 throughout, and the pelvic list amplitude is 1.66 rv degrees; the cycle duration is
Dc = RLc / rv seconds.

rv = v / Ht is the normalised speed (1/s, leg heights per second), Ht = ``model.hip_height`` (floor to hip
joint centre). t in [0, 1) is the normalised cycle time, t = 0 at the right heel strike; the left leg is the
same curve half a cycle later. Regimes: b for 0.5 <= rv < 1.3, c for rv >= 1.3 (u_c = (rv - 1.3) / 1.7); the
low-speed regime a (rv < 0.5) only enters as the continuous ramp of the amplitudes. Angles in degrees
inside the tables, radians out; lengths in metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._curves import pchip_rows

__all__ = ["RV_RANGE", "CycleLaws", "speed_range", "cycle_laws", "pelvis_translation", "pelvis_rotation",
           "tilt_amplitude_deg", "thorax_torsion", "sagittal_angles", "REGIME_C_RV", "HIP_POINTS", "KNEE_POINTS",
           "ANKLE_POINTS"]

#: Normalised speeds rv = v / Ht (1/s) accepted by ``walk``: Boulic's regimes b and c (rv >= 0.5, where
#: the laws do not depend on the low-speed regime a) up to 2.3, above which the stance leg of this model can
#: no longer span a step with a bent knee (and the arm arc would exceed the paper's 30 deg).
RV_RANGE = (0.5, 2.3)

#: Start of Boulic's regime c and its width (1/s): u_c = (rv - 1.3) / 1.7 grows from 0 to 1 over rv in [1.3, 3].
REGIME_C_RV = (1.3, 1.7)

#: Sagittal control points (Boulic's flexion curves), one row per point: (t, dt/du_c, degrees, d degrees/du_c),
#: u_c = (rv - 1.3) / 1.7 clipped at 0, so the rows give regime b at u_c = 0 and regime c above. Flexion and
#: dorsiflexion positive. The ankle's fourth abscissa is the toe-off time Ds / Dc (marked None).
HIP_POINTS = ((-0.1, 0.2, 25.0, 5.0), (0.5, 0.0, -15.0, 0.0), (0.9, 0.0, 25.0, 6.0))
KNEE_POINTS = ((0.17, -0.05, 3.0, 22.0), (0.4, 0.0, 3.0, 0.0), (0.75, -0.05, 70.0, -5.0),
               (1.0, -0.03, 3.0, 3.0))
ANKLE_POINTS = ((0.0, 0.0, -3.0, 5.0), (0.08, 0.0, -18.0, 4.0), (0.5, -0.1, 8.0, -3.0), (None, 0.0, -20.0, -8.0),
                (0.85, 0.0, -3.0, 5.0))

#: Thorax torsion control points: (t, degrees per unit rv), counter to the pelvic torsion.
THORAX_TORSION_POINTS = ((0.1, -4 / 3), (0.4, 1.5), (0.6, 4 / 3), (0.9, -1.5))

#: Regime b has the hip's first and last points at the same phase (x = -0.1 = 0.9 - 1); this smallest u_c
#: separates them by 2e-8, the limit of regime c, so the hip curve is continuous at rv = 1.3.
_HIP_MIN_U = 1e-7


def speed_range(model) -> tuple[float, float]:
    """Walking speeds (m/s) accepted for ``model``: ``RV_RANGE`` times Ht = ``model.hip_height``."""
    return RV_RANGE[0] * model.hip_height, RV_RANGE[1] * model.hip_height


@dataclass(frozen=True)
class CycleLaws:
    """Boulic's spatio-temporal laws at normalised speeds rv (arrays of rv's shape).

    Attributes
    ----------
    rel_stride : RLc = 1.346 sqrt(rv), the stride (cycle length) in units of Ht.
    cycle_s : Dc = RLc / rv, the cycle duration, seconds.
    stance_s : Ds = 0.752 Dc - 0.143, the stance (support) duration, seconds.
    swing_s : Db = 0.248 Dc + 0.143, the swing (balance) duration, seconds.
    stance_fraction : Ds / Dc, the toe-off time in the normalised cycle.
    double_support_fraction : 2 (Ds / Dc - 1/2), both double supports of a cycle together.
    """

    rel_stride: np.ndarray
    cycle_s: np.ndarray
    stance_s: np.ndarray
    swing_s: np.ndarray
    stance_fraction: np.ndarray
    double_support_fraction: np.ndarray


def cycle_laws(rv) -> CycleLaws:
    """Boulic's spatio-temporal laws for normalised speed rv = v / Ht (1/s), vectorised (``CycleLaws``). At rest
    (rv = 0) their limits: no stride, endless cycles, stance fraction 0.752."""
    rv = np.asarray(rv, dtype=np.float64)
    rel = 1.346 * np.sqrt(rv)
    with np.errstate(divide="ignore"):
        dc = 1.346 / np.sqrt(rv)  # RLc / rv
    ds = 0.752 * dc - 0.143
    fraction = 0.752 - 0.143 / dc
    return CycleLaws(rel_stride=rel, cycle_s=dc, stance_s=ds, swing_s=0.248 * dc + 0.143,
                     stance_fraction=fraction, double_support_fraction=2.0 * (fraction - 0.5))


def pelvis_translation(t, rv) -> np.ndarray:
    """Oscillations of the spine origin about uniform progression, (..., 3) = (forward, left, up), metres.

    up = -Av + Av sin 2pi(2t - 0.35), Av = 0.015 rv (never above the mean height); left = Al sin 2pi(t - 0.1),
    Al = -0.032 (over the right leg at t = 0.35); forward = Afb sin 2pi(2t + 2s), s = 0.625 - Ds/Dc,
    Afb = 0.021 (slowest at mid-stance). Below rv = 0.5 the amplitudes follow the quadratic laws scaled to
    join continuously. The walk uses the forward and left components; its height comes from the stance legs
    (``pelvis_height``), not from the vertical law.
    """
    t = np.asarray(t, dtype=np.float64)
    rv = np.asarray(rv, dtype=np.float64)
    low = np.minimum(rv, 0.5)
    ramp = 4.0 * (low - low * low)  # 1 at rv >= 0.5, continuous quadratic below
    av = 0.015 * rv
    al = -0.032 * ramp
    afb = 0.021 * ramp
    shift = 0.625 - cycle_laws(rv).stance_fraction
    up = -av + av * np.sin(2 * np.pi * (2 * t - 0.35))
    left = al * np.sin(2 * np.pi * (t - 0.1))
    fwd = afb * np.sin(2 * np.pi * (2 * t + 2 * shift))
    return np.stack(np.broadcast_arrays(fwd, left, up), axis=-1)


def tilt_amplitude_deg(rv) -> np.ndarray:
    """Boulic's tilt amplitude A1 (degrees): 2 from rv = 0.5 on, 8 rv - 8 rv^2 below (continuous)."""
    rv = np.asarray(rv, dtype=np.float64)
    low = np.minimum(rv, 0.5)
    return np.where(rv >= 0.5, 2.0, 8.0 * low - 8.0 * low * low)


def pelvis_rotation(t, rv) -> np.ndarray:
    """Pelvis rotations (..., 3) = (torsion about z, forward tilt about y, list about x), radians.

    torsion = 4 rv cos(2 pi t) deg (right hip forward at the right heel strike); tilt = A1 (1 - sin 2pi(2t -
    0.1)) deg forward, A1 = 2 (8 rv - 8 rv^2 below rv = 0.5); list: piecewise cosines with breaks at 0, 0.15,
    0.5, 0.65, peak 2 A2 = 3.32 rv deg, the swing side dropping.
    """
    t = np.asarray(t, dtype=np.float64)
    rv = np.asarray(rv, dtype=np.float64)
    tt = np.mod(t, 1.0)
    a1 = tilt_amplitude_deg(rv)
    torsion = 4.0 * rv * np.cos(2 * np.pi * tt)
    tilt = a1 * (1.0 - np.sin(2 * np.pi * (2 * tt - 0.1)))
    a2 = 1.66 * rv
    h = np.mod(tt, 0.5)  # the second half mirrors the first with the opposite sign
    shape = np.where(h < 0.15, 1.0 - np.cos(np.pi * h / 0.15), 1.0 + np.cos(np.pi * (h - 0.15) / 0.35))
    lst = np.where(tt < 0.5, -a2, a2) * shape
    return np.deg2rad(np.stack(np.broadcast_arrays(torsion, tilt, lst), axis=-1))


def _by_rv(t, rv, *extra):
    """Broadcast t, rv (and extra per-sample parameters) and group the samples by distinct parameter values:
    (shape, flat t, unique parameter rows (U, n), row index per sample)."""
    arrs = np.broadcast_arrays(np.asarray(t, dtype=np.float64), np.asarray(rv, dtype=np.float64),
                               *[np.asarray(e, dtype=np.float64) for e in extra])
    shape = arrs[0].shape
    par = np.stack([a.reshape(-1) for a in arrs[1:]], axis=-1)
    key = par[:, 0] if par.shape[1] == 1 else par[:, 0] + 1j * par[:, 1]  # at most two parameters
    _, first, inv = np.unique(key, return_index=True, return_inverse=True)
    return shape, arrs[0].reshape(-1), par[first], inv.reshape(-1)


def thorax_torsion(t, rv) -> np.ndarray:
    """Thorax torsion about the vertical (radians), in the pelvic torsion's sign convention and in opposite
    phase to it: periodic PCHIP through ``THORAX_TORSION_POINTS`` (degrees per unit rv)."""
    shape, tt, par, rows = _by_rv(t, rv)
    r = par[:, 0]
    x = np.broadcast_to([p[0] for p in THORAX_TORSION_POINTS], (len(r), len(THORAX_TORSION_POINTS)))
    y = np.stack([c * r for _, c in THORAX_TORSION_POINTS], axis=-1)
    return np.deg2rad(pchip_rows(x, y, tt, rows)).reshape(shape)


def _points(table, u_c, stance_fraction=None):
    """Control abscissae and values (U, K) of a table of (t, dt/du_c, deg, d deg/du_c) rows at regime-c progress
    u_c (U,)."""
    x = np.stack([(stance_fraction if x0 is None else x0 + dx * u_c) for x0, dx, _, _ in table], -1)
    y = np.stack([y0 + dy * u_c for _, _, y0, dy in table], -1)
    return x, y


def sagittal_angles(t, rv, stance_fraction) -> np.ndarray:
    """Boulic's hip, knee and ankle flexion (..., 3), radians (+ flexion / dorsiflexion), regimes b and c.

    Periodic PCHIP through ``HIP_POINTS``, ``KNEE_POINTS`` and ``ANKLE_POINTS``; ``stance_fraction`` is the
    ankle's toe-off abscissa. Used for the swing foot's path (their planar forward kinematics) and the foot's
    toe-up pitch at heel strike; the legs' joints themselves come from the IK.
    """
    shape, tt, par, rows = _by_rv(t, rv, stance_fraction)
    u_c = np.clip((par[:, 0] - REGIME_C_RV[0]) / REGIME_C_RV[1], 0.0, None)
    hip = pchip_rows(*_points(HIP_POINTS, np.maximum(u_c, _HIP_MIN_U)), tt, rows)
    knee = pchip_rows(*_points(KNEE_POINTS, u_c), tt, rows)
    ankle = pchip_rows(*_points(ANKLE_POINTS, u_c, par[:, 1]), tt, rows)
    return np.deg2rad(np.stack([hip, knee, ankle], axis=-1)).reshape(shape + (3,))
