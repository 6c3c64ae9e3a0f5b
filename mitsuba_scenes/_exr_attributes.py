"""Checks of the extra header attributes ``mitsuba_scenes.exr.write_exr`` writes: the value types the OpenEXR
Python binding (3.x) writes faithfully. It wraps ints beyond int32 and Rationals beyond int32 / uint32 silently,
and fails only at write time (as an OSError there) on None, dicts, tuples of str, empty lists, float64 vectors
other than (1,), (2,), (3,), ...; these are refused up front, naming the key."""

from __future__ import annotations

from fractions import Fraction
from typing import Mapping

import numpy as np

__all__ = ["check_attributes"]

#: Attribute names written by ``write_exr`` and never overridden by ``attributes``.
_RESERVED = ("channels", "compression", "dataWindow", "displayWindow", "lineOrder", "pixelAspectRatio",
             "screenWindowCenter", "screenWindowWidth", "type")

_INT32 = (-2**31, 2**31 - 1)
#: Shapes of float arrays the OpenEXR binding writes as typed attributes (V2, V3, M33, M44; (1,) a double).
_FLOAT_SHAPES = ((1,), (2,), (3,), (3, 3), (4, 4))
_ATTRIBUTE_TYPES = ("int in [-2**31, 2**31 - 1], float, str, fractions.Fraction (numerator int32, denominator "
                    "in [1, 2**32 - 1]), a non-empty list/tuple of str, or a real array of shape (1,), (2,), (3,), "
                    "(3, 3), (4, 4) (integers: (2,) or (3,) int32), other 1-D float arrays as float32 vectors")


def check_attributes(attributes) -> dict:
    """``attributes`` (None or a mapping of extra EXR header attributes) checked and converted to the types the
    OpenEXR binding writes faithfully (it drops or wraps others silently, or fails at write time); ValueError
    naming the key otherwise, or for a structural name (``_RESERVED``)."""
    if attributes is None:
        return {}
    if not isinstance(attributes, Mapping):
        raise ValueError(f"attributes must be a mapping (dict) of name -> value, got {type(attributes).__name__}")
    out = {}
    for key, value in attributes.items():
        if not isinstance(key, str) or not key:
            raise ValueError(f"attributes keys must be non-empty str, got {key!r}")
        if key in _RESERVED:
            raise ValueError(f"attributes must not set the structural EXR attribute {key!r} "
                             f"(reserved: {', '.join(_RESERVED)})")
        out[key] = _attribute_value(key, value)
    return out


def _attribute_value(key: str, value):
    """``value`` as an OpenEXR header value; ValueError naming ``attributes[key]`` otherwise."""
    bad = ValueError(f"attributes[{key!r}] must be an {_ATTRIBUTE_TYPES}; got {type(value).__name__} {value!r:.60}")
    if isinstance(value, (bool, np.bool_)):
        raise bad
    if isinstance(value, (int, np.integer)):
        if not _INT32[0] <= int(value) <= _INT32[1]:
            raise bad
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    if isinstance(value, str):
        return value
    if isinstance(value, Fraction):
        if not (_INT32[0] <= value.numerator <= _INT32[1] and value.denominator <= 2**32 - 1):
            raise bad
        return value
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, str) for v in value):
        return [str(v) for v in value]
    if not isinstance(value, (list, tuple, np.ndarray)) or isinstance(value, (list, tuple)) and not value:
        raise bad
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):
        raise bad from None
    if arr.dtype.kind in "iu" and arr.shape in ((2,), (3,)):
        if arr.min() < _INT32[0] or arr.max() > _INT32[1]:
            raise bad
        return np.ascontiguousarray(arr, dtype=np.int32)
    if arr.dtype.kind != "f" or arr.ndim != 1 and arr.shape not in _FLOAT_SHAPES:
        raise bad
    if arr.shape in _FLOAT_SHAPES:
        return np.ascontiguousarray(arr, dtype=np.float64 if arr.dtype == np.float64 else np.float32)
    return np.ascontiguousarray(arr, dtype=np.float32)  # written as a float32 vector
