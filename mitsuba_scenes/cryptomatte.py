"""Cryptomatte ID mattes for the EXR frames (Psyop Cryptomatte specification 1.2.0; NumPy and mmh3).

What a compositor's Cryptomatte node (Nuke, Blender, Fusion, ...) needs, per the specification:

- IDs: MurmurHash3_x86_32 (seed 0) of the UTF-8 bytes of each object name, turned into a float32 by a bit
  copy whose exponent is kept inside [1, 254] (exponent bits 0 or 255 -> toggle bit 23), so no ID is a zero,
  denormal, inf or NaN (:func:`name_id`).
- Channels: layer ``{type}00`` holds ranks 0 and 1 as ``R`` = ID of rank 0, ``G`` = its coverage, ``B`` = ID
  of rank 1, ``A`` = its coverage; ``{type}01`` ranks 2 and 3, and so on. Ranks are sorted by coverage; a
  pixel with nothing in it has ID 0 and coverage 0. Float32 channels (an ID does not survive half floats).
- Header: ``cryptomatte/<key>/name`` = the type name, ``/hash`` = "MurmurHash3_32", ``/conversion`` =
  "uint32_to_float32", ``/manifest`` = JSON {name: 8 hex digits of the float ID's bits}. The key is the
  first 7 hex digits of the type name's own ID (the specification's suggestion, as the Nuke plug-in does).

With one ray per pixel centre (paper Section 5) each pixel shows exactly one object: rank 0 is that object
with coverage 1, every other rank is (0, 0). :func:`encode` takes those per-pixel ids (from the exact
analytic tracer, the same ids as the ``segment_id`` channel); :func:`decode` reads the layer back.

MurmurHash3 comes from the ``mmh3`` package (checked against the specification's and the reference
implementation's published values in tests/test_cryptomatte.py).
"""

from __future__ import annotations

import json
import re
import struct
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

__all__ = ["TYPE_NAME", "murmurhash3_32", "hash_to_float32", "name_id", "id_hex", "layer_key", "encode",
           "decode", "CryptomatteLayer"]

#: Default Cryptomatte type name (the layer prefix), as renderers name their per-object mattes.
TYPE_NAME = "CryptoObject"

_M32 = 0xFFFFFFFF


def murmurhash3_32(data: bytes | str, seed: int = 0) -> int:
    """MurmurHash3_x86_32 of ``data`` (a str is hashed as its UTF-8 bytes) as an unsigned 32-bit int (the
    ``mmh3`` package: Austin Appleby's reference implementation, smhasher MurmurHash3.cpp)."""
    import mmh3

    key = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    return mmh3.hash(key, seed & _M32, signed=False)


def hash_to_float32(h: int) -> np.float32:
    """The specification's ``uint32_to_float32``: the bits of ``h`` as a float32, with bit 23 toggled when
    the exponent bits are all 0 (zero, denormals) or all 1 (inf, NaN), so the ID is a normal number."""
    h &= _M32
    exponent = (h >> 23) & 0xFF
    if exponent in (0, 255):
        h ^= 1 << 23
    return np.array([h], dtype=np.uint32).view(np.float32)[0]


def name_id(name: str) -> np.float32:
    """The float32 Cryptomatte ID of ``name``: ``hash_to_float32(murmurhash3_32(name))``."""
    return hash_to_float32(murmurhash3_32(name))


def id_hex(value) -> str:
    """The 8 hex digits of a float32 ID's bits (little-endian value), as the manifest stores them."""
    return f"{int(np.array([value], dtype=np.float32).view(np.uint32)[0]):08x}"


def layer_key(type_name: str) -> str:
    """The 7-character metadata key of a Cryptomatte type: the first 7 hex digits of its name's ID."""
    return id_hex(name_id(type_name))[:7]


def encode(ids, names: Sequence[str], *, type_name: str = TYPE_NAME) -> tuple[dict, dict]:
    """Cryptomatte channels and header attributes of one frame with one object per pixel.

    Parameters
    ----------
    ids : (H, W) integers: 0 = nothing (background), k >= 1 = ``names[k - 1]``.
    names : the object names (distinct, non-empty); all of them go into the manifest.
    type_name : the Cryptomatte type (layer prefix), default ``TYPE_NAME``; a dotted prefix such as
        "ViewLayer.CryptoObject" names the channels "ViewLayer.CryptoObject00.R" ... as Blender writes them.

    Returns
    -------
    ``({type_name + "00": (H, W, 4) float32 (rank-0 ID, coverage, rank-1 ID, coverage)}, attributes)``, the
    attributes being the four ``cryptomatte/<key>/...`` strings.

    Raises
    ------
    ValueError for repeated or empty names, ids outside [0, len(names)], or a bad ``type_name``.
    """
    names = [str(n) for n in names]
    if len(set(names)) != len(names) or any(not n for n in names):
        raise ValueError(f"names must be distinct non-empty object names, got {names!r}")
    if not re.fullmatch(r"[A-Za-z_][\w.\-]*", type_name) or type_name.endswith("."):
        raise ValueError(f"type_name must be a layer name such as 'CryptoObject', got {type_name!r}")
    ids = np.asarray(ids)
    if ids.ndim != 2 or not np.issubdtype(ids.dtype, np.integer):
        raise ValueError(f"ids must be an (H, W) integer array, got dtype {ids.dtype} shape {ids.shape}")
    if ids.size and (ids.min() < 0 or ids.max() > len(names)):
        raise ValueError(f"ids must be in [0, {len(names)}] (0 = nothing, k = names[k - 1]), "
                         f"got values in [{ids.min()}, {ids.max()}]")
    table = np.array([0.0, *[name_id(n) for n in names]], dtype=np.float32)  # 0.0 = no object
    layer = np.zeros(ids.shape + (4,), dtype=np.float32)
    layer[..., 0] = table[ids]
    layer[..., 1] = (ids > 0).astype(np.float32)  # one sample per pixel: full coverage of its one object
    key = layer_key(type_name)
    manifest = json.dumps({n: id_hex(table[k + 1]) for k, n in enumerate(names)}, separators=(",", ":"))
    attrs = {f"cryptomatte/{key}/name": type_name, f"cryptomatte/{key}/hash": "MurmurHash3_32",
             f"cryptomatte/{key}/conversion": "uint32_to_float32", f"cryptomatte/{key}/manifest": manifest}
    return {f"{type_name}00": layer}, attrs


@dataclass(frozen=True, eq=False)
class CryptomatteLayer:
    """One Cryptomatte type of a file, as read by :func:`decode`.

    Attributes
    ----------
    name : the type name ("CryptoObject"); key : its 7-character metadata key.
    manifest : object name -> float32 ID (from the header's JSON manifest; empty if it has none).
    ids, coverage : (H, W, R) float32, rank r in ``[..., r]`` (R = 2 per ``{name}NN`` layer).
    """

    name: str
    key: str
    manifest: Mapping[str, np.float32]
    ids: np.ndarray
    coverage: np.ndarray

    def matte(self, name: str) -> np.ndarray:
        """(H, W) float32 coverage of the object ``name``: the coverage of every rank whose ID is its ID
        (the decoders' rule; works without a manifest, since the ID is the name's hash)."""
        return np.where(self.ids == name_id(name), self.coverage, np.float32(0)).sum(axis=-1, dtype=np.float32)

    def names(self) -> np.ndarray:
        """(H, W) object array: the manifest name of each pixel's rank-0 ID ("" where there is none or the
        manifest does not know it)."""
        lookup = {id_hex(v): n for n, v in self.manifest.items()}
        bits = self.ids[..., 0].view(np.uint32)
        out = np.full(bits.shape, "", dtype=object)
        for b in np.unique(bits):
            out[bits == b] = lookup.get(f"{int(b):08x}", "")
        return out


def decode(channels: Mapping[str, np.ndarray], attributes: Mapping[str, object],
           type_name: str | None = None) -> CryptomatteLayer | None:
    """The Cryptomatte type ``type_name`` (default: the first by name) of a file's channels
    ({channel name: (H, W) array}) and header attributes; None if it has none.

    Channels ``{name}NN.R/G/B/A`` (NN = 00, 01, ...) are gathered in order, as the Nuke and Blender decoders
    do; the manifest values are unpacked from their hex bits.
    """
    found = {}
    for attr, value in attributes.items():
        m = re.fullmatch(r"cryptomatte/([0-9a-zA-Z]{1,7})/name", attr)
        if m:
            found[str(value)] = m.group(1)
    if not found or (type_name is not None and type_name not in found):
        return None
    name = type_name if type_name is not None else sorted(found)[0]
    key = found[name]
    layers = sorted({c[:-2] for c in channels if re.fullmatch(re.escape(name) + r"\d+\.R", c)
                     and all(f"{c[:-2]}.{x}" in channels for x in "GBA")})
    if not layers:
        return None
    ids = np.stack([channels[f"{lay}.{c}"] for lay in layers for c in "RB"], axis=-1).astype(np.float32)
    cov = np.stack([channels[f"{lay}.{c}"] for lay in layers for c in "GA"], axis=-1).astype(np.float32)
    raw = attributes.get(f"cryptomatte/{key}/manifest")
    manifest = {}
    if raw:
        manifest = {n: struct.unpack("<f", struct.pack("<I", int(h, 16)))[0] for n, h in json.loads(raw).items()}
        manifest = {n: np.float32(v) for n, v in manifest.items()}
    return CryptomatteLayer(name=name, key=key, manifest=manifest, ids=ids, coverage=cov)
