"""Minimal safetensors writer/reader (F32, F16, BF16, and I8 with per-row scales).

File: 8-byte little-endian header length N, N bytes of JSON header
{name: {"dtype": "F32"|"F16"|"BF16", "shape": [...], "data_offsets": [begin, end]},
"__metadata__": {str: str}}, then the raw little-endian tensor bytes (offsets relative to the
end of the header). Tensors are written in name order, contiguous; the header is padded with
spaces to a multiple of 8. Reading always gives float32 (F16 / BF16 widen exactly).

I8: a tensor of two or more dims stored as symmetric int8 per row (first dim): q = round(a / s)
with s = max|row| / 127 (float32, 1 for an all-zero row), beside an F32 tensor `<name>.scale`
of shape [rows]; reading gives q * s (float32), as runtime/weights.cpp does, and never returns
the `.scale` tensors themselves.

A model file may keep its shape encoder in a shared file (tools/train/shrink_models.py): its
`__metadata__.shape_encoder_file` names that file (relative to the model file's folder) and
`shape_encoder_crc32` the CRC-32 (zlib) of that file's tensor data; load_model() merges the
`shape_encoder.*` tensors from there, as runtime/weights.cpp does."""
import json
import os
import struct
import zlib

import numpy as np
import torch

DTYPES = ("F32", "F16", "BF16", "I8")
SCALE = ".scale"


def quantize_rows(a):
    """-> (int8 array, float32 scales [rows]) of a float array with >= 2 dims (see the docstring)."""
    rows = a.reshape(a.shape[0], -1).astype(np.float64)
    s = (np.abs(rows).max(axis=1) / 127.0).astype(np.float32)
    s[s == 0] = 1.0
    q = np.clip(np.rint(rows / s[:, None].astype(np.float64)), -127, 127).astype(np.int8)
    return q.reshape(a.shape), s


def dequantize_rows(q, s):
    return (q.reshape(q.shape[0], -1).astype(np.float32) * s[:, None]).reshape(q.shape)


def _bytes(a, dtype):
    if dtype == "F32":
        return a.astype("<f4", copy=False).tobytes()
    if dtype == "F16":
        return a.astype("<f2").tobytes()            # IEEE round to nearest even
    if dtype == "BF16":
        return torch.from_numpy(a).to(torch.bfloat16).view(torch.int16).numpy().astype("<i2").tobytes()
    raise ValueError("unknown dtype %r (one of %s)" % (dtype, ", ".join(DTYPES)))


def save(path, tensors, metadata=None, dtypes=None):
    """dtypes: {name: "F32" | "F16" | "BF16" | "I8"} (default F32 for every tensor)."""
    dtypes = dict(dtypes or {})
    arrays = {}
    for n, t in tensors.items():
        arrays[n] = t.detach().cpu().to(torch.float32).contiguous().numpy() if torch.is_tensor(t) \
            else np.ascontiguousarray(np.asarray(t, dtype=np.float32))
    for n in [n for n in arrays if dtypes.get(n) == "I8"]:
        if arrays[n].ndim < 2:
            raise ValueError("I8 needs a tensor of two or more dims, %s has %d" % (n, arrays[n].ndim))
        arrays[n], arrays[n + SCALE] = quantize_rows(arrays[n])
        dtypes[n + SCALE] = "F32"
    names = sorted(arrays)
    header, blobs, off = {}, [], 0
    for n in names:
        a = arrays[n]
        dt = dtypes.get(n, "F32")
        b = a.astype("<i1").tobytes() if dt == "I8" else _bytes(a, dt)
        header[n] = {"dtype": dt, "shape": list(a.shape), "data_offsets": [off, off + len(b)]}
        blobs.append(b)
        off += len(b)
    if metadata:
        header["__metadata__"] = {str(k): str(v) for k, v in metadata.items()}
    h = json.dumps(header, separators=(",", ":")).encode("utf-8")
    h += b" " * ((8 - len(h) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(h)))
        f.write(h)
        for b in blobs:
            f.write(b)


def _read(path):
    with open(path, "rb") as f:
        raw = f.read()
    (n,) = struct.unpack("<Q", raw[:8])
    header = json.loads(raw[8:8 + n].decode("utf-8"))
    meta = header.pop("__metadata__", {}) or {}
    return raw, 8 + n, header, meta


def load(path, with_dtypes=False):
    """-> (dict name -> float32 torch tensor, metadata dict) [, {name: stored dtype}]."""
    raw, base, header, meta = _read(path)
    out, dts = {}, {}
    for name, info in header.items():
        dt = info["dtype"]
        b, e = info["data_offsets"]
        if dt == "F32":
            a = np.frombuffer(raw, dtype="<f4", count=(e - b) // 4, offset=base + b).astype(np.float32)
        elif dt == "F16":
            a = np.frombuffer(raw, dtype="<f2", count=(e - b) // 2, offset=base + b).astype(np.float32)
        elif dt == "BF16":
            u = np.frombuffer(raw, dtype="<u2", count=(e - b) // 2, offset=base + b).astype(np.uint32) << 16
            a = u.view(np.float32)
        elif dt == "I8":
            a = np.frombuffer(raw, dtype="<i1", count=e - b, offset=base + b)
        else:
            raise ValueError("%s: tensor %s has dtype %s (F32, F16, BF16 and I8 are read)" % (path, name, dt))
        out[name] = a.reshape(info["shape"])
        dts[name] = dt
    for name in [n for n in out if dts[n] == "I8"]:
        s = out.pop(name + SCALE, None)
        if s is None or s.shape != (out[name].shape[0],):
            raise ValueError("%s: I8 tensor %s needs an F32 %s%s of shape [%d]"
                             % (path, name, name, SCALE, out[name].shape[0]))
        dts.pop(name + SCALE)
        out[name] = dequantize_rows(out[name], s.astype(np.float32))
    out = {n: torch.from_numpy(np.array(a, dtype=np.float32)) for n, a in out.items()}
    return (out, meta, dts) if with_dtypes else (out, meta)


def data_crc32(path):
    """CRC-32 (zlib) of a file's tensor data (every byte after the header), 8 hex digits."""
    raw, base, _, _ = _read(path)
    return "%08x" % (zlib.crc32(raw[base:]) & 0xffffffff)


def load_model(path, with_dtypes=False):
    """load(), plus the `shape_encoder.*` tensors of the file named by
    `__metadata__.shape_encoder_file` (checked against `shape_encoder_crc32`)."""
    tensors, meta, dts = load(path, with_dtypes=True)
    ref = meta.get("shape_encoder_file")
    if ref:
        enc = os.path.join(os.path.dirname(os.path.abspath(path)), ref)
        if any(k.startswith("shape_encoder.") for k in tensors):
            raise ValueError("%s: names shape_encoder_file %s but holds shape_encoder.* tensors too" % (path, enc))
        if not os.path.exists(enc):
            raise ValueError("%s: its shape_encoder_file %s does not exist" % (path, enc))
        want = meta.get("shape_encoder_crc32")
        if want and data_crc32(enc) != want:
            raise ValueError("%s: its shape_encoder_file %s has data CRC-32 %s, expected %s"
                             % (path, enc, data_crc32(enc), want))
        et, _, edt = load(enc, with_dtypes=True)
        for k in et:
            if k.startswith("shape_encoder."):
                tensors[k], dts[k] = et[k], edt[k]
    return (tensors, meta, dts) if with_dtypes else (tensors, meta)
