"""Minimal safetensors writer/reader (no external dependency).

Layout: u64 LE header length N, JSON header padded with spaces so 8+N is a multiple of 8,
then the raw little-endian C-contiguous tensor data without gaps.
"""

import json
import struct

import numpy as np
import torch

_NP = {"F32": np.float32, "F16": np.float16, "U8": np.uint8, "I64": np.int64, "I32": np.int32,
       "F64": np.float64, "I8": np.int8, "BOOL": np.bool_}
_TORCH = {torch.float32: "F32", torch.float16: "F16", torch.uint8: "U8", torch.int64: "I64",
          torch.int32: "I32", torch.float64: "F64", torch.int8: "I8", torch.bool: "BOOL"}


class SafetensorsError(ValueError):
    pass


def _as_numpy(t):
    if isinstance(t, torch.Tensor):
        if t.dtype not in _TORCH:
            raise SafetensorsError(f"unsupported dtype {t.dtype}")
        return _TORCH[t.dtype], t.detach().cpu().contiguous().numpy()
    a = np.ascontiguousarray(t)
    for k, v in _NP.items():
        if a.dtype == v:
            return k, a
    raise SafetensorsError(f"unsupported dtype {a.dtype}")


def save_safetensors(path, tensors, metadata=None):
    """tensors: ordered dict name -> torch.Tensor or numpy array (written in the given order).
    metadata: dict of str -> str."""
    header, blobs, off = {}, [], 0
    if metadata:
        if not all(isinstance(k, str) and isinstance(v, str) for k, v in metadata.items()):
            raise SafetensorsError("metadata keys and values must be strings")
        header["__metadata__"] = dict(metadata)
    for name, t in tensors.items():
        dt, a = _as_numpy(t)
        b = a.astype(a.dtype.newbyteorder("<"), copy=False).tobytes()
        header[name] = {"dtype": dt, "shape": list(a.shape), "data_offsets": [off, off + len(b)]}
        blobs.append(b)
        off += len(b)
    h = json.dumps(header, separators=(",", ":")).encode("utf-8")
    h += b" " * ((8 - (8 + len(h)) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(h)))
        f.write(h)
        for b in blobs:
            f.write(b)


def load_safetensors(path, as_torch=True):
    """Returns (tensors: dict name -> tensor/array in file order, metadata: dict)."""
    with open(path, "rb") as f:
        data = f.read()
    if len(data) < 8:
        raise SafetensorsError(f"{path}: file too short")
    (n,) = struct.unpack("<Q", data[:8])
    if 8 + n > len(data):
        raise SafetensorsError(f"{path}: header length {n} exceeds file size {len(data)}")
    try:
        header = json.loads(data[8:8 + n].decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise SafetensorsError(f"{path}: bad header JSON: {e}")
    meta = header.pop("__metadata__", {}) or {}
    body = memoryview(data)[8 + n:]
    out = {}
    for name, info in header.items():
        dt, shape, (b, e) = info["dtype"], info["shape"], info["data_offsets"]
        if dt not in _NP:
            raise SafetensorsError(f"{path}: tensor '{name}': unsupported dtype {dt}")
        npdt = np.dtype(_NP[dt]).newbyteorder("<")
        if e > len(body) or e - b != int(np.prod(shape, dtype=np.int64)) * npdt.itemsize:
            raise SafetensorsError(f"{path}: tensor '{name}': bad data_offsets {[b, e]} for shape {shape}")
        a = np.frombuffer(body[b:e], dtype=npdt).reshape(shape).astype(npdt.newbyteorder("="))
        out[name] = torch.from_numpy(a.copy()) if as_torch else a
    return out, meta
