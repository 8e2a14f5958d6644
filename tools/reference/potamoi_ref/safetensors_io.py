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
    if not isinstance(header, dict):
        raise SafetensorsError(f"{path}: header is not a JSON object")
    meta = header.pop("__metadata__", {}) or {}
    body = memoryview(data)[8 + n:]
    out, ranges = {}, []
    for name, info in header.items():
        b, e, shape, npdt = _checked_entry(path, name, info, len(body))
        ranges.append((b, e, name))
        a = np.frombuffer(body[b:e], dtype=npdt).reshape(shape).astype(npdt.newbyteorder("="))
        out[name] = torch.from_numpy(a.copy()) if as_torch else a
    # Two tensors sharing bytes is a corrupt file (the engine refuses it too).
    ranges.sort()
    for (_, e0, n0), (b1, _, n1) in zip(ranges, ranges[1:]):
        if b1 < e0:
            raise SafetensorsError(f"{path}: tensors '{n0}' and '{n1}' overlap")
    return out, meta


def _is_int(v):
    return isinstance(v, int) and not isinstance(v, bool)


def _checked_entry(path, name, info, body_len):
    """(begin, end, shape, dtype) of one header entry, or SafetensorsError saying what is wrong."""
    where = f"{path}: tensor '{name}'"
    if not isinstance(info, dict) or not {"dtype", "shape", "data_offsets"} <= info.keys():
        raise SafetensorsError(f"{where}: expected an object with dtype, shape and data_offsets")
    dt, shape, offsets = info["dtype"], info["shape"], info["data_offsets"]
    if dt not in _NP:
        raise SafetensorsError(f"{where}: unsupported dtype {dt}")
    if not isinstance(shape, list) or not all(_is_int(d) and d >= 0 for d in shape):
        raise SafetensorsError(f"{where}: shape must be a list of non-negative integers, got {shape}")
    if not (isinstance(offsets, list) and len(offsets) == 2 and all(_is_int(o) for o in offsets)):
        raise SafetensorsError(f"{where}: data_offsets must be two integers, got {offsets}")
    b, e = offsets
    npdt = np.dtype(_NP[dt]).newbyteorder("<")
    if not 0 <= b <= e <= body_len or e - b != int(np.prod(shape, dtype=object)) * npdt.itemsize:
        raise SafetensorsError(f"{where}: bad data_offsets {offsets} for shape {shape} "
                               f"({body_len} bytes of data)")
    return b, e, shape, npdt


def stored_dtypes(path):
    """The set of dtypes ("F32", "F16", ...) of a file's tensors, from its header alone."""
    with open(path, "rb") as f:
        head = f.read(8)
        if len(head) < 8:
            raise SafetensorsError(f"{path}: file too short")
        (n,) = struct.unpack("<Q", head)
        try:
            header = json.loads(f.read(n).decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as e:
            raise SafetensorsError(f"{path}: bad header JSON: {e}")
    if not isinstance(header, dict):
        raise SafetensorsError(f"{path}: header is not a JSON object")
    return {v["dtype"] for k, v in header.items() if k != "__metadata__" and isinstance(v, dict)
            and "dtype" in v}
