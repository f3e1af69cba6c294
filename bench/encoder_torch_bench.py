"""PyTorch side of bench/encoder_bench.cpp: the model file's shape encoder (tools/train/model.py
encode_shapes: voxelisation + tools/train/sparse.py convolutions + mean) on the same clouds, CPU,
eval + no_grad, the same threads. Usage: encoder_torch_bench.py WEIGHTS CLOUDS_FILE THREADS REPEATS
-> prints 'descriptors_per_s X' (best of REPEATS)."""
import json
import os
import sys
import time

import numpy as np
import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools", "train"))
import model as M  # noqa: E402
import safetensors_io  # noqa: E402


def main():
    wpath, cpath, threads, reps = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    torch.set_num_threads(threads)
    tensors, meta = safetensors_io.load_model(wpath)
    cfg = dict(M.DEFAULT_CONFIG)
    cfg.update(json.loads(meta["model_card"])["config"])
    net = M.FruitletMatcher(cfg).eval()
    net.load_state_dict(tensors, strict=False)
    raw = open(cpath, "rb").read()
    n = int(np.frombuffer(raw, np.int32, 1, 0)[0])
    off, clouds = 4, []
    for _ in range(n):
        k = int(np.frombuffer(raw, np.int32, 1, off)[0])
        off += 4
        clouds.append(np.frombuffer(raw, np.float32, 3 * k, off).reshape(k, 3).astype(np.float64))
        off += 12 * k
    best = 0.0
    with torch.no_grad():
        net.encode_shapes(clouds)  # warm-up
        for _ in range(reps):
            t0 = time.perf_counter()
            net.encode_shapes(clouds)
            best = max(best, n / (time.perf_counter() - t0))
    print("descriptors_per_s %.3f" % best)


if __name__ == "__main__":
    main()
