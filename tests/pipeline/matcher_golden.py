"""Writes a randomly initialised FruitletMatcher (tools/train/model.py, DEFAULT_CONFIG) and a
golden file of synthetic cluster pairs written by tools/train/export.py's golden_tensors (the
shipped model's golden code), plus a file with one tensor of the wrong shape. Used by tests/pipeline/matcher_test.cpp
until a trained model ships in models/, and by bench/matcher_bench.cpp (PyTorch side).
Usage: matcher_golden.py OUT_DIR [PAIRS] [SEED]"""
import json
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools", "train"))
import export  # noqa: E402
import model as M  # noqa: E402
import safetensors_io  # noqa: E402


def synthetic_pairs(G, T, rng):
    """Pairs of fruitlet-like clouds: ellipsoid caps ~1 cm, B = A moved, some dropped."""
    pairs = []
    for g in range(G):
        na = int(rng.integers(1, T + 1))
        centres = rng.normal(0, 0.02, (na, 3))
        shapes = [(rng.uniform(0.004, 0.008, 3), int(rng.integers(60, 400))) for _ in range(na)]
        def cloud(c, sh, jitter):
            ax, n = sh
            u = rng.normal(size=(n, 3))
            u /= np.linalg.norm(u, axis=1, keepdims=True)
            u[:, 2] = -np.abs(u[:, 2])                        # the visible half
            return (c + u * ax + rng.normal(0, jitter, (n, 3))).astype(np.float32)
        a = [cloud(centres[i], shapes[i], 2e-4) for i in range(na)]
        keep = [i for i in range(na) if rng.uniform() > 0.2] or [0]
        perm = rng.permutation(keep)
        shift = rng.normal(0, 0.003, 3)
        b = [cloud(centres[i] + shift, shapes[i], 2e-4) for i in perm][:T]
        pairs.append((a, b))
    return pairs


def main():
    out = sys.argv[1]
    G = int(sys.argv[2]) if len(sys.argv) > 2 else 4
    seed = int(sys.argv[3]) if len(sys.argv) > 3 else 0
    torch.set_num_threads(int(os.environ.get("POMONA_TORCH_THREADS", "1")))
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    cfg = dict(M.DEFAULT_CONFIG)
    net = M.FruitletMatcher(cfg).eval()
    # Non-zero biases so that every bias path is exercised.
    with torch.no_grad():
        for name, p in net.named_parameters():
            if name.endswith("bias"):
                p.copy_(torch.randn_like(p) * 0.05)
    T = cfg["max_tokens"]
    threshold = 0.1
    card = {"format": "pomona-assoc-1", "config": cfg, "threshold": threshold, "note": "random weights (test)"}
    os.makedirs(out, exist_ok=True)
    tensors = dict(net.state_dict())
    safetensors_io.save(os.path.join(out, "random.safetensors"), tensors, {"model_card": json.dumps(card)})
    bad = dict(tensors)
    bad["layers.1.cross_block.attn.k.weight"] = bad["layers.1.cross_block.attn.k.weight"][:, :128]
    safetensors_io.save(os.path.join(out, "bad.safetensors"), bad, {"model_card": json.dumps(card)})

    pairs = synthetic_pairs(G, T, rng)
    g_out = export.golden_tensors(net, None, pairs, cfg, threshold)
    safetensors_io.save(os.path.join(out, "random.golden.safetensors"), g_out, {"threshold": repr(threshold)})
    print("pairs", G, "fruitlets", len(g_out["point_counts"]), "matches", int((g_out["matches0"] >= 0).sum()))


if __name__ == "__main__":
    main()
