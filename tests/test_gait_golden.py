"""The gait's output, bit for bit: every walk of ``walker.testing.CONSTRAINT_WALKS`` against stored arrays.

A guard for refactoring the gait without changing it: each walk (at ``SAMPLES_PER_STEP`` samples per step,
with the symmetry shortcut on where it applies and off everywhere) is compared with ``np.array_equal``,
array by array and meta value by meta value, against ``tests/data/gait_golden.npz``. ``DENSE_CASES`` add
walks at 40 samples per step, where phases between the sparse samples (a push-off cap that binds briefly)
show; they are stored as the SHA-256 of each array (dtype, shape and bytes) to keep the file small.

Bit equality only holds where floating point rounds as it did when the file was written: NumPy's SIMD
kernels (sin, cos, ...) and OpenBLAS's matrix-product kernels differ between CPU generations in the last
bit. The file therefore stores a fingerprint of those primitives (``_fp_fingerprint``); on a machine that
rounds differently the comparison is skipped with the reason, and everywhere else it is exact.

Regenerate only when the gait changes on purpose (say so in that commit)::

    python tests/test_gait_golden.py --write [--overwrite]
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest

import walker
from walker.testing import CONSTRAINT_WALKS

GOLDEN = Path(__file__).with_name("data") / "gait_golden.npz"
SAMPLES_PER_STEP = 7
_MAPPINGS = ("joints", "phase", "contact")
_ARRAYS = ("times", "centers", "semi_axes", "rotations", "body", "anchors")


def _cases():
    """(case id, walk name, symmetric flag) for every stored walk."""
    out = []
    for name, (_, _, _, path) in CONSTRAINT_WALKS.items():
        uniform_straight = path is None or (path.is_straight and path.is_uniform)
        out.append((f"{name}/direct", name, False))
        if uniform_straight:
            out.append((f"{name}/symmetric", name, True))
    return out


CASES = _cases()

#: (case id, walk, symmetric, samples per step) compared by digest.
DENSE_CASES = [("straight_150_18/direct@40", "straight_150_18", False, 40),
               ("right_turn_150_17/direct@40", "right_turn_150_17", False, 40)]


def _walk(name: str, symmetric: bool, samples_per_step: int = SAMPLES_PER_STEP) -> walker.Motion:
    height, speed, steps, path = CONSTRAINT_WALKS[name]
    return walker.walk(walker.HumanModel(height), speed, steps, samples_per_step, path=path, symmetric=symmetric)


def _digest(a: np.ndarray) -> str:
    a = np.ascontiguousarray(a)
    return hashlib.sha256(f"{a.dtype.str}{a.shape}".encode() + a.tobytes()).hexdigest()


def _arrays(motion: walker.Motion) -> dict[str, np.ndarray]:
    out = {k: np.asarray(getattr(motion, k)) for k in _ARRAYS}
    for group in _MAPPINGS:
        for key, value in getattr(motion, group).items():
            out[f"{group}.{key}"] = np.asarray(value)
    return out


def _fp_fingerprint() -> str:
    """SHA-256 of the float64 primitives the gait is made of, on fixed inputs: stacked 3x3 and 4x4 matrix
    products (OpenBLAS), einsum, the transcendental ufuncs (NumPy's SIMD dispatch), powers, interp, cumsum."""
    rng = np.random.default_rng(20261215)
    x = rng.uniform(-3.0, 3.0, 4099)
    u = rng.uniform(0.0, 1.0, 4099)
    A3, B3 = rng.normal(size=(2, 513, 3, 3))
    A4, B4 = rng.normal(size=(2, 513, 4, 4))
    parts = [np.sin(x), np.cos(x), np.tan(x), np.arctan2(x, u - 0.5), np.arccos(2 * u - 1), np.arcsin(2 * u - 1),
             np.sqrt(u), np.hypot(x, u), np.tanh(x), np.exp(x), np.log(u), u ** 3, u ** 1.5, u ** 8, np.mod(x, 1.0),
             A3 @ B3, A4 @ B4, np.einsum("...ij,...j->...i", A4, B4[..., 0]), np.linalg.norm(A3, axis=-1),
             np.interp(x, np.sort(x[:100]), u[:100]), np.cumsum(u), np.deg2rad(x)]
    h = hashlib.sha256()
    for p in parts:
        h.update(np.ascontiguousarray(p, dtype=np.float64).tobytes())
    return h.hexdigest()


def write_golden(overwrite: bool = False) -> Path:
    """Compute every case and store it (with the fingerprint and each motion's meta as JSON)."""
    if GOLDEN.exists() and not overwrite:
        raise FileExistsError(f"{GOLDEN} exists; pass --overwrite to replace it")
    data = {"fingerprint": np.array(_fp_fingerprint()), "numpy_version": np.array(np.__version__)}
    for case, name, symmetric in CASES:
        m = _walk(name, symmetric)
        for key, value in _arrays(m).items():
            data[f"{case}/{key}"] = value
        data[f"{case}/meta_json"] = np.array(json.dumps(dict(m.meta), sort_keys=True))
    for case, name, symmetric, sps in DENSE_CASES:
        for key, value in _arrays(_walk(name, symmetric, sps)).items():
            data[f"{case}/{key}.sha256"] = np.array(_digest(value))
    GOLDEN.parent.mkdir(exist_ok=True)
    np.savez_compressed(GOLDEN, **data)
    return GOLDEN


@pytest.fixture(scope="module")
def golden():
    if not GOLDEN.is_file():
        pytest.fail(f"golden file {GOLDEN} is missing (python tests/test_gait_golden.py --write)")
    with np.load(GOLDEN, allow_pickle=False) as npz:
        data = {k: npz[k] for k in npz.files}
    if str(data["fingerprint"]) != _fp_fingerprint():
        pytest.skip("floating point on this machine rounds differently from the one that wrote the golden "
                    f"gait (NumPy {data['numpy_version']} there, {np.__version__} here): bit equality is "
                    "undefined here")
    return data


@pytest.mark.parametrize("case, name, symmetric", CASES, ids=[c[0] for c in CASES])
def test_walk_is_bit_identical_to_the_golden_arrays(golden, case, name, symmetric):
    m = _walk(name, symmetric)
    arrays = _arrays(m)
    stored = {k[len(case) + 1:]: v for k, v in golden.items() if k.startswith(case + "/")}
    assert sorted(arrays) == sorted(k for k in stored if k != "meta_json")
    for key, value in arrays.items():
        ref = stored[key]
        assert value.dtype == ref.dtype and value.shape == ref.shape, key
        if not np.array_equal(value, ref):
            diff = np.abs(value.astype(np.float64) - ref.astype(np.float64))
            pytest.fail(f"{case}: {key} differs from the golden arrays at {int(np.count_nonzero(diff))} of "
                        f"{diff.size} entries (largest difference {diff.max():.3g})")
    assert json.loads(str(stored["meta_json"])) == json.loads(json.dumps(dict(m.meta), sort_keys=True))


@pytest.mark.parametrize("case, name, symmetric, sps", DENSE_CASES, ids=[c[0] for c in DENSE_CASES])
def test_densely_sampled_walk_is_bit_identical(golden, case, name, symmetric, sps):
    arrays = _arrays(_walk(name, symmetric, sps))
    stored = {k[len(case) + 1:-len(".sha256")]: str(v) for k, v in golden.items() if k.startswith(case + "/")}
    assert sorted(arrays) == sorted(stored)
    changed = [key for key, value in arrays.items() if _digest(value) != stored[key]]
    assert not changed, f"{case}: {changed} differ from the golden gait"


if __name__ == "__main__":
    if "--write" not in sys.argv[1:]:
        sys.exit("usage: python tests/test_gait_golden.py --write [--overwrite]")
    print(f"wrote {write_golden(overwrite='--overwrite' in sys.argv[1:])}")
