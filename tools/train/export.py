"""Export a trained matcher to a safetensors file (+ golden parity file).

    /usr/bin/python3 tools/train/export.py --checkpoint tools/train/runs/matcher.pt \
        --pretrained tools/train/runs/pretrain.pt --out models/pomona_assoc.safetensors \
        --data DATASET [--golden-pairs 4] [--no-compact]

Writes <out> with every weight of the inference model (names in MODEL.md), plus the
pre-training decoder under `shape_decoder.` when --pretrained is given (not needed for
association), and `__metadata__.model_card` = JSON (format, config, threshold, data,
validation P/R/F1, date, commands). Also writes <out without .safetensors>.golden.safetensors
(MODEL.md, "Golden file"). By default the result is then compacted as the shipped models are
(tools/train/shrink_models.py --only <out>): F16 where the golden pairs keep parity, the shape
encoder taken from <out's folder>/pomona_shape_encoder.safetensors when it is that encoder, no
decoder or early heads, a slim golden of the stored weights. --no-compact keeps the
self-contained fp32 file and the full golden file."""
import argparse
import datetime
import json
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import runtime_setup  # noqa: E402
import data  # noqa: E402
import evaluate as E  # noqa: E402
import model as M  # noqa: E402
import safetensors_io  # noqa: E402

FORMAT = "pomona-assoc-1"


def golden_path(out):
    base = out[:-len(".safetensors")] if out.endswith(".safetensors") else out
    return base + ".golden.safetensors"


def build_golden(net, dec, caps, pairs, cfg, threshold, n_pairs, full=False):
    """Inputs and outputs of a few dataset pairs (the largest), computed exactly as inference does."""
    pairs = sorted(pairs, key=lambda p: (-(len(caps[p["a"]].fruitlets) + len(caps[p["b"]].fruitlets)),
                                         p["a"], p["b"]))[:n_pairs]
    pb = data.PairBatcher(caps, pairs, cfg["max_tokens"], cfg["pos_mode"], pos_norm=cfg.get("pos_norm", "none"))
    samples = [pb.sample(None, p, train=False) for p in pairs]
    out = golden_tensors(net, dec, [s["clouds"] for s in samples], cfg, threshold, full=full)
    meta = {"format": FORMAT + "-golden", "threshold": repr(float(threshold)),
            "pairs": json.dumps([{"a": p["a"], "b": p["b"], "day_gap": p["day_gap"],
                                  "a_masks": [k[1] for k in s["keys"][0]],
                                  "b_masks": [k[1] for k in s["keys"][1]]}
                                 for p, s in zip(pairs, samples)]),
            "layout": "see tools/train/MODEL.md, section 'Golden file'"}
    return out, meta


def golden_tensors(net, dec, pair_clouds, cfg, threshold, full=False):
    """The golden file's tensors for pairs given as (clouds of A, clouds of B); dec: the
    pre-training decoder (its first levels are recorded too, with full) or None.
    The default (slim) file holds what the runtime's golden test compares: the inputs (points
    packed, one row per point), the shape descriptors, corners, the last layer's log
    assignment, matches and scores. full adds the intermediates for debugging a port (voxels,
    the last encoder level, positional descriptors, tokens, every layer's log assignment, and
    the decoder levels); every layer's heads must then be real (not dropped from the file)."""
    T = cfg["max_tokens"]
    G = len(pair_clouds)
    clouds, index = [], []
    for g, sides in enumerate(pair_clouds):
        for side in range(2):
            for t, c in enumerate(sides[side]):
                clouds.append(np.asarray(c, np.float32))
                index.append((g, side, t))
    F_ = len(clouds)
    out = {"points": np.concatenate(clouds, 0).reshape(-1, 3),
           "point_counts": np.array([len(c) for c in clouds], np.float32),
           "token_index": np.array(index, np.float32)}
    net.eval()
    with torch.no_grad():
        cor = np.stack([c for sides in pair_clouds for side in sides
                        for c in M.image_corners(side, cfg["pos_mode"], cfg.get("pos_norm", "none"))]).astype(np.float32)
        out["corners"] = cor
        corners = torch.zeros(G, 2, T, M.pos_dim(cfg))
        shape = torch.zeros(G, 2, T, cfg["shape_dim"]) if cfg["use_shape"] else None
        counts = torch.tensor([[len(a), len(b)] for a, b in pair_clouds])
        for f, (g, side, t) in enumerate(index):
            corners[g, side, t] = torch.from_numpy(cor[f])
        if cfg["use_pos"] and full:
            out["pos_descriptors"] = net.positional_encoder(torch.from_numpy(cor)).numpy()
        if cfg["use_shape"]:
            vox = M.voxelize(clouds, cfg["voxel_size"])
            desc, coarse = net.shape_encoder(vox, F_)
            if full:
                out["voxels"] = vox.C.numpy().astype(np.float32)
                out["encoder.stride16.coords"] = coarse.C.numpy().astype(np.float32)
                out["encoder.stride16.feats"] = coarse.F.numpy()
            out["shape_descriptors"] = desc.numpy()
            for f, (g, side, t) in enumerate(index):
                shape[g, side, t] = desc[f]
            if dec is not None and full:
                nf = min(2, F_)
                v2 = M.voxelize(clouds[:nf], cfg["voxel_size"])
                d2, c2 = net.shape_encoder(v2, nf)
                levels, _ = dec(d2, c2, None)
                for li, (h, logit, _) in enumerate(levels):
                    out["decoder.level%d.coords" % li] = h.C.numpy().astype(np.float32)
                    out["decoder.level%d.logits" % li] = logit.numpy()
        if full:
            out["tokens"] = net.tokens(shape, corners).numpy()
        layers = net(shape, corners, counts, all_layers=full)
        if full:
            out["log_assignment_layers"] = torch.stack(layers, 0).numpy()
        P = layers[-1]
        views = M.views_of(cfg)
        if views != [0.0]:  # log_assignment, matches and scores: the views' mean (MODEL.md 7)
            P = view_log_assign(net, pair_clouds, views[0], cfg, counts)
            for d in views[1:]:
                P = P + view_log_assign(net, pair_clouds, d, cfg, counts)
            P = P / len(views)
        out["log_assignment"] = P.numpy()
        m0 = np.full((G, T), -2, np.float32)
        m1 = np.full((G, T), -2, np.float32)
        sc = np.zeros((G, T), np.float32)
        for g in range(G):
            na, nb = int(counts[g, 0]), int(counts[g, 1])
            a, b, s = M.assign_matches(P[g], na, nb, threshold, M.assignment_of(cfg))
            m0[g, :na], m1[g, :nb], sc[g, :na] = a.numpy(), b.numpy(), s.numpy()
        out["matches0"], out["matches1"], out["scores0"] = m0, m1, sc
        out["counts"] = counts.numpy().astype(np.float32)
    return out


def view_log_assign(net, pair_clouds, deg, cfg, counts):
    """The last layer's P [G, T+1, T+1] of the pairs with every cloud turned about z by deg."""
    T = cfg["max_tokens"]
    turned = [[[M.turned_about_z(c, deg) for c in side] for side in sides] for sides in pair_clouds]
    corners = torch.zeros(len(turned), 2, T, M.pos_dim(cfg))
    shape = torch.zeros(len(turned), 2, T, cfg["shape_dim"]) if cfg["use_shape"] else None
    desc = net.encode_shapes([c for sides in turned for side in sides for c in side]) if cfg["use_shape"] else None
    f = 0
    for g, sides in enumerate(turned):
        for side in range(2):
            cor = M.image_corners(sides[side], cfg["pos_mode"], cfg.get("pos_norm", "none"))
            for t in range(len(sides[side])):
                corners[g, side, t] = torch.from_numpy(np.asarray(cor[t], np.float32))
                if shape is not None:
                    shape[g, side, t] = desc[f]
                f += 1
    return net(shape, corners, counts, all_layers=False)[-1]


def golden_clouds(g):
    """The clouds of a golden file's tensors, in fruitlet order: `points` packed [sum n, 3]
    (this format) or zero-padded [F, Pmax, 3] (files written before the packed form)."""
    pc = [int(n) for n in g["point_counts"].reshape(-1).tolist()]
    pts = np.asarray(g["points"], np.float32)
    if pts.ndim == 3:
        return [pts[f, :n] for f, n in enumerate(pc)]
    offs = np.concatenate([[0], np.cumsum(pc)])
    return [pts[offs[f]:offs[f + 1]] for f in range(len(pc))]


def golden_pair_clouds(g):
    """[(clouds of A, clouds of B)] of a golden file's tensors (the input of golden_tensors)."""
    clouds = golden_clouds(g)
    idx = np.asarray(g["token_index"]).astype(np.int64)
    G = int(np.asarray(g["counts"]).shape[0])
    pairs = [([], []) for _ in range(G)]
    for f, (gi, side, t) in enumerate(idx.tolist()):
        lst = pairs[gi][side]
        while len(lst) <= t:
            lst.append(None)
        lst[t] = clouds[f]
    return pairs


def model_from_checkpoint(ck):
    """The matcher of a training checkpoint (dict), in eval mode."""
    cfg = dict(M.DEFAULT_CONFIG)
    cfg.update(ck["config"])
    net = M.FruitletMatcher(cfg)
    net.load_state_dict(ck["state_dict"], strict=True)
    return net.eval()


def export(checkpoint, out, pretrained=None, data_root=None, golden_pairs=4, golden_split="val",
           command=None, compact=False, log=print):
    """compact: then tools/train/shrink_models.py's form (fp16 where parity allows, the shape
    encoder from the folder's shared file when it is that one, no decoder / early heads, a slim
    golden of the stored weights); else one self-contained fp32 file and a full golden."""
    ck = torch.load(checkpoint)
    net = model_from_checkpoint(ck)
    cfg = net.cfg
    tensors = dict(net.state_dict())
    dec = None
    if pretrained and cfg["use_shape"]:
        pk = torch.load(pretrained)
        dsd = {k[len("shape_decoder."):]: v for k, v in pk["state_dict"].items() if k.startswith("shape_decoder.")}
        dec = M.ShapeDecoder(cfg["shape_dim"], cfg["decoder_channels"])
        dec.load_state_dict(dsd, strict=True)
        dec.eval()
        tensors.update({"shape_decoder." + k: v for k, v in dsd.items()})
    vm = ck.get("val_metrics") or {}
    card = {
        "format": FORMAT,
        "config": cfg,
        "threshold": ck["threshold"],
        "ablation": ck.get("ablation"),
        "decoder_included": dec is not None,
        "data": {"path": ck.get("data"), "train_pairs": ck.get("n_train_pairs"), "val_pairs": ck.get("n_val_pairs")},
        "validation": {"precision": vm.get("mean", {}).get("precision"), "recall": vm.get("mean", {}).get("recall"),
                       "f1": vm.get("mean", {}).get("f1"), "averaging": "mean per pair",
                       "micro": vm.get("micro"), "pairs": vm.get("pairs")},
        "training": {"best_epoch": ck.get("best_epoch"), "epochs_run": ck.get("epochs_run"), "steps": ck.get("steps"),
                     "batch": ck.get("batch"), "wall_s": ck.get("wall_s"), "pretrained": ck.get("pretrained"),
                     "step_time_s": ck.get("step_time_s"), "budget_minutes": ck.get("budget_minutes"),
                     "runs": ck.get("runs"), "threads": ck.get("threads"), "gap_power": ck.get("gap_power"),
                     "augmentation": ck.get("aug"), "lr": ck.get("lr"),
                     "init": ck.get("init"),  # fine-tuned from: that run's command, data and budget
                     "rethreshold": ck.get("rethreshold")},  # threshold chosen afresh under another assignment rule
        "date": datetime.datetime.now().isoformat(timespec="seconds"),
        "trained": ck.get("date"),
        "command": {"train": ck.get("command"), "export": command or " ".join(sys.argv)},
    }
    if ck.get("test"):
        card["test"] = ck["test"]  # held-out results the training script measured (e.g. trackplant.py's folds)
    os.makedirs(os.path.dirname(os.path.abspath(out)) or ".", exist_ok=True)
    safetensors_io.save(out, tensors, {"model_card": json.dumps(card, sort_keys=True)})
    gpath = None
    if data_root and golden_pairs > 0:
        caps, pairs = data.load_dataset(data_root, [golden_split])
        if not pairs:
            caps, pairs = data.load_dataset(data_root)
        g, meta = build_golden(net, dec, caps, pairs, cfg, ck["threshold"], golden_pairs, full=not compact)
        gpath = golden_path(out)
        safetensors_io.save(gpath, g, meta)
    if compact:
        import shrink_models
        shrink_models.shrink(os.path.dirname(os.path.abspath(out)), only=[os.path.basename(out)], log=log)
        card = json.loads(safetensors_io.load(out)[1]["model_card"])
    return out, gpath, card


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--pretrained", default=None)
    ap.add_argument("--out", default="models/pomona_assoc.safetensors")
    ap.add_argument("--data", default=None, help="dataset for the golden pairs")
    ap.add_argument("--golden-pairs", type=int, default=4)
    ap.add_argument("--golden-split", default="val")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--no-compact", dest="compact", action="store_false",
                    help="one self-contained fp32 file (with the decoder and every head) and a full golden "
                         "file, instead of tools/train/shrink_models.py's form")
    a = ap.parse_args()
    runtime_setup.setup(a.threads)
    out, g, card = export(a.checkpoint, a.out, a.pretrained, a.data, a.golden_pairs, a.golden_split,
                          command="/usr/bin/python3 " + " ".join(sys.argv), compact=a.compact)
    print("wrote", out, "and", g, "| threshold", card["threshold"], "| val", card["validation"]["f1"])


if __name__ == "__main__":
    main()
