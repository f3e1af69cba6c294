"""Minimal safetensors writer/reader (F32, F16, BF16).

File: 8-byte little-endian header length N, N bytes of JSON header
{name: {"dtype": "F32"|"F16"|"BF16", "shape": [...], "data_offsets": [begin, end]},
"__metadata__": {str: str}}, then the raw little-endian tensor bytes (offsets relative to the
end of the header). Tensors are written in name order, contiguous; the header is padded with
spaces to a multiple of 8. Reading always gives float32 (F16 / BF16 widen exactly).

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

DTYPES = ("F32", "F16", "BF16")


def _bytes(a, dtype):
    if dtype == "F32":
        return a.astype("<f4", copy=False).tobytes()
    if dtype == "F16":
        return a.astype("<f2").tobytes()            # IEEE round to nearest even
    if dtype == "BF16":
        return torch.from_numpy(a).to(torch.bfloat16).view(torch.int16).numpy().astype("<i2").tobytes()
    raise ValueError("unknown dtype %r (one of %s)" % (dtype, ", ".join(DTYPES)))


def save(path, tensors, metadata=None, dtypes=None):
    """dtypes: {name: "F32" | "F16" | "BF16"} (default F32 for every tensor)."""
    names = sorted(tensors)
    dtypes = dtypes or {}
    header, blobs, off = {}, [], 0
    for n in names:
        t = tensors[n]
        a = t.detach().cpu().to(torch.float32).contiguous().numpy() if torch.is_tensor(t) \
            else np.ascontiguousarray(np.asarray(t, dtype=np.float32))
        dt = dtypes.get(n, "F32")
        b = _bytes(a, dt)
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
        else:
            raise ValueError("%s: tensor %s has dtype %s (F32, F16 and BF16 are read)" % (path, name, dt))
        out[name] = torch.from_numpy(a.reshape(info["shape"]).copy())
        dts[name] = dt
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
