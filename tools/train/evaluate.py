"""Association metrics: precision / recall / F1, mean per pair and micro, overall and by day gap.

    /usr/bin/python3 tools/train/evaluate.py --model models/pomona_assoc.safetensors \
        --data DATASET --split test [--threshold T] [--json out.json]

Per pair: TP = predicted matches that are ground-truth matches; P = TP / #predicted (1 when
nothing is predicted), R = TP / #ground-truth matches (1 when there are none), F1 = 2PR/(P+R)
(0 when P+R = 0). "mean" averages P, R, F1 over pairs (the paper's figures); "micro" pools TP
and counts over all pairs. Only fruitlets with a cloud take part (the model cannot see others)."""
import argparse
import json
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import runtime_setup  # noqa: E402
import data  # noqa: E402
import model as M  # noqa: E402
import safetensors_io  # noqa: E402

# Below 0.01 for models under the optimal assignment, whose true matches on scans of another
# species can carry exp(P) of a few thousandths (ties go to the lowest threshold).
THRESHOLDS = [0.001, 0.002, 0.005] + [round(0.01 * i, 2) for i in range(1, 100)]


def prepare(net, caps, pairs, cfg, shape_cache=None):
    """Clean (unaugmented) padded inputs for a list of pairs. shape_cache: {(capture, mask): [256]}
    (computed with net.shape_encoder when None and the model uses shape)."""
    T = cfg["max_tokens"]
    pb = data.PairBatcher(caps, pairs, T, cfg["pos_mode"], pos_norm=cfg.get("pos_norm", "none"))
    samples = [pb.sample(None, p, train=False) for p in pairs]
    if cfg["use_shape"] and shape_cache is None:
        shape_cache = encode_all(net, caps, samples)
    return collate(samples, cfg, lambda key, flip: shape_cache[key] if shape_cache else None)


def prepare_views(net, caps, pairs, cfg):
    """One prepared batch per view of cfg (model.views_of): every scan of the pairs turned about
    the vertical by the view's angle (model.turned_about_z, as Matcher::Run does)."""
    views = M.views_of(cfg)
    if views == [0.0]:
        return [prepare(net, caps, pairs, cfg)]
    names = {n for p in pairs for n in (p["a"], p["b"])}
    out = []
    for d in views:
        turned = dict(caps)
        for n in names:
            c = caps[n]
            turned[n] = data.Capture(n, [data.Fruitlet(f.mask_id, M.turned_about_z(f.points, d), f.fruitlet_id)
                                         for f in c.fruitlets], c.detections, c.labels)
        out.append(prepare(net, turned, pairs, cfg))
    return out


def view_candidates(net, batches, cfg):
    """candidates() of the log assignment averaged over the views' batches (prepare_views)."""
    P = log_assign(net, batches[0])
    for b in batches[1:]:
        P = P + log_assign(net, b)
    return candidates(P / len(batches), batches[0]["counts"], M.assignment_of(cfg))


def encode_all(net, caps, samples):
    keys = sorted({k for s in samples for side in s["keys"] for k in side})
    clouds = []
    for cap, mid in keys:
        clouds.append(next(f.points for f in caps[cap].fruitlets if f.mask_id == mid))
    net.eval()
    with torch.no_grad():
        d = net.encode_shapes(clouds)
    return {k: d[i] for i, k in enumerate(keys)}


def collate(samples, cfg, shape_of):
    B, T = len(samples), cfg["max_tokens"]
    pd = M.pos_dim(cfg)
    shp = torch.zeros(B, 2, T, cfg["shape_dim"]) if cfg["use_shape"] else None
    cor = torch.zeros(B, 2, T, pd)
    cnt = torch.zeros(B, 2, dtype=torch.int64)
    m0 = torch.full((B, T), -2, dtype=torch.int64)
    m1 = torch.full((B, T), -2, dtype=torch.int64)
    for b, s in enumerate(samples):
        for side in range(2):
            n = len(s["keys"][side])
            cnt[b, side] = n
            if n:
                cor[b, side, :n] = torch.from_numpy(np.stack(s["corners"][side]).astype(np.float32))
            if shp is not None:
                for t, key in enumerate(s["keys"][side]):
                    shp[b, side, t] = shape_of(key, s["flip"])
        m0[b, :len(s["m"][0])] = torch.from_numpy(s["m"][0])
        m1[b, :len(s["m"][1])] = torch.from_numpy(s["m"][1])
    gaps = [s["day_gap"] for s in samples]
    return {"shape": shp, "corners": cor, "counts": cnt, "m0": m0, "m1": m1, "day_gap": gaps}


def log_assign(net, batch, chunk=256):
    net.eval()
    outs = []
    with torch.no_grad():
        n = batch["counts"].shape[0]
        for i in range(0, n, chunk):
            sl = slice(i, i + chunk)
            shp = batch["shape"][sl] if batch["shape"] is not None else None
            outs.append(net(shp, batch["corners"][sl], batch["counts"][sl], all_layers=False)[-1])
    return torch.cat(outs, 0)


def candidates(P, counts, rule="mutual"):
    """Per pair the candidates [(i, j, score)] of the assignment rule (model.assign_matches;
    threshold applied later)."""
    out = []
    for b in range(P.shape[0]):
        na, nb = int(counts[b, 0]), int(counts[b, 1])
        m0, _, sc = M.assign_matches(P[b], na, nb, -1.0, rule)
        out.append([(i, int(m0[i]), float(sc[i])) for i in range(na) if m0[i] >= 0])
    return out


def pair_prf(pred, gt_m0):
    gt = {(i, int(j)) for i, j in enumerate(gt_m0.tolist()) if j >= 0}
    tp = len(pred & gt)
    p = tp / len(pred) if pred else 1.0
    r = tp / len(gt) if gt else 1.0
    f = 2 * p * r / (p + r) if p + r > 0 else 0.0
    return tp, len(pred), len(gt), p, r, f


def summarize(records):
    def agg(rs):
        if not rs:
            return None
        tp, npred, ngt = (sum(r[k] for r in rs) for k in (0, 1, 2))
        mp = tp / npred if npred else 1.0
        mr = tp / ngt if ngt else 1.0
        return {"pairs": len(rs),
                "mean": {"precision": float(np.mean([r[3] for r in rs])),
                         "recall": float(np.mean([r[4] for r in rs])),
                         "f1": float(np.mean([r[5] for r in rs]))},
                "micro": {"precision": mp, "recall": mr,
                          "f1": 2 * mp * mr / (mp + mr) if mp + mr > 0 else 0.0}}
    res = agg(records)
    gaps = sorted({r[6] for r in records})
    res["by_day_gap"] = {str(g): agg([r for r in records if r[6] == g]) for g in gaps}
    return res


def metrics(cands, batch, threshold):
    recs = []
    for b, cs in enumerate(cands):
        pred = {(i, j) for i, j, s in cs if s > threshold}
        recs.append(pair_prf(pred, batch["m0"][b]) + (batch["day_gap"][b],))
    return summarize(recs)


def best_threshold(cands, batch, thresholds=THRESHOLDS):
    """Threshold maximising the mean per-pair F1 (lowest such threshold on ties)."""
    best = None
    for t in thresholds:
        m = metrics(cands, batch, t)
        if best is None or m["mean"]["f1"] > best[1]["mean"]["f1"] + 1e-12:
            best = (t, m)
    return best


def net_from_tensors(tensors, cfg):
    """A FruitletMatcher (eval mode) holding an exported file's tensors. The pre-training decoder
    is ignored; the heads of the layers before the last may be absent (tools/train/shrink_models.py
    drops them: inference uses only the last layer's head) and then keep their initialisation."""
    net = M.FruitletMatcher(cfg)
    sd = {k: v for k, v in tensors.items() if not k.startswith("shape_decoder.")}
    missing, unexpected = net.load_state_dict(sd, strict=False)
    last = "match_assignment.%d." % (cfg["n_layers"] - 1)
    bad = [k for k in missing if not k.startswith("match_assignment.") or k.startswith(last)]
    if bad or unexpected:
        raise ValueError("tensors do not fit the model card's config: missing %s, unexpected %s"
                         % (bad, list(unexpected)))
    return net.eval()


def load_exported(path):
    """The model of an exported file (F32 / F16 / BF16, its shape encoder from the shared file
    when the file names one), its config and model card."""
    tensors, meta = safetensors_io.load_model(path)
    card = json.loads(meta["model_card"])
    cfg = dict(M.DEFAULT_CONFIG)
    cfg.update(card["config"])
    return net_from_tensors(tensors, cfg), cfg, card


def fmt(m):
    s = "pairs %d  mean P %.1f R %.1f F1 %.1f | micro P %.1f R %.1f F1 %.1f" % (
        m["pairs"], 100 * m["mean"]["precision"], 100 * m["mean"]["recall"], 100 * m["mean"]["f1"],
        100 * m["micro"]["precision"], 100 * m["micro"]["recall"], 100 * m["micro"]["f1"])
    return s


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--split", default="test")
    ap.add_argument("--threshold", type=float, default=None, help="default: the model card's")
    ap.add_argument("--json", default=None)
    ap.add_argument("--threads", type=int, default=None)
    a = ap.parse_args()
    runtime_setup.setup(a.threads)
    net, cfg, card = load_exported(a.model)
    th = card["threshold"] if a.threshold is None else a.threshold
    caps, pairs = data.load_dataset(a.data, [a.split])
    batches = prepare_views(net, caps, pairs, cfg)
    m = metrics(view_candidates(net, batches, cfg), batches[0], th)
    print("%s split, threshold %g: %s" % (a.split, th, fmt(m)))
    for g, mg in m["by_day_gap"].items():
        print("  day gap %s: %s" % (g, fmt(mg)))
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"split": a.split, "threshold": th, "model": a.model, "metrics": m}, f, indent=1)


if __name__ == "__main__":
    main()
