"""Matcher training (paper Sec. III-C..III-E) on top of the pre-trained, frozen shape encoder.

    /usr/bin/python3 tools/train/train.py --data DATASET --pretrained tools/train/runs/pretrain.pt \
        --out tools/train/runs/matcher.pt --minutes 35 [--ablation no-shape|no-pos|no-pretrain]

Design for a 60-minute CPU budget: the shape encoder is frozen after pre-training, and each
training fruitlet's shape descriptor is cached for --variants augmented versions (half of them
mirrored in x, used when the pair is flipped; each with a random rotation <= 14 deg, jitter and
point drop). Positional corners are recomputed every step from the fully augmented clouds
(data.augment_image). Adam; lr warm-up over the first 5 % of the run (the paper's 10 of 200
epochs) then linear decay from 1e-4 to 0; the run ends at --epochs or --minutes, whichever comes
first (progress = max(step/steps, elapsed/budget) drives the schedule; the budget includes
building the shape cache, about 12 ms per fruitlet and variant on one loaded core). After every epoch the
validation pairs are matched, the threshold maximising mean per-pair F1 is found, and the best
model (by that F1) is kept with its threshold.

Ablations: no-shape (tokens = positional descriptor only), no-pos (tokens = Linear(shape) only),
no-pretrain (the shape encoder keeps its random initialisation; it is still frozen)."""
import argparse
import datetime
import hashlib
import json
import math
import os
import sys
import time

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import runtime_setup  # noqa: E402
import resume  # noqa: E402
import data  # noqa: E402
import evaluate as E  # noqa: E402
import model as M  # noqa: E402


def shape_variant(rng, pts, flip, max_deg=14.0):
    aug = data.MATCHER_AUG
    p = np.asarray(pts, np.float64)
    n = len(p)
    keep = max(min(n, aug["min_points"]), int(round(n * rng.uniform(aug["keep_min"], 1.0))))
    if keep < n:
        p = p[rng.choice(n, keep, replace=False)]
    c = p.mean(0)
    q = (p - c) @ data.random_rotation(rng, max_deg).T + c
    q = q + rng.normal(scale=aug["jitter_m"], size=q.shape)
    if flip:
        q[:, 0] = -q[:, 0]
    return q


def build_shape_cache(net, caps, pairs, variants, rng, log, extra=None):
    """{(capture, mask): tensor [variants, 256]}; rows [0, V/2) unflipped, [V/2, V) flipped.
    extra: more clouds by key (data.merge_split_clouds), encoded the same way."""
    keys = sorted({(n, f.mask_id) for p in pairs for n in (p["a"], p["b"]) for f in caps[n].fruitlets})
    pts = {(n, f.mask_id): f.points for n in caps for f in caps[n].fruitlets}
    if extra:
        keys += sorted(extra, key=repr)
        pts.update(extra)
    half = max(1, variants // 2)
    clouds = [shape_variant(rng, pts[k], v >= half) for k in keys for v in range(2 * half)]
    t0 = time.time()
    net.eval()
    with torch.no_grad():
        d = net.encode_shapes(clouds, chunk=128)
    log("shape cache: %d fruitlets x %d variants in %.0fs" % (len(keys), 2 * half, time.time() - t0))
    d = d.view(len(keys), 2 * half, -1)
    return {k: d[i] for i, k in enumerate(keys)}, half


def load_pretrained_encoder(net, pretrained):
    """Loads a shape encoder into net: from a pretrain.py checkpoint (.pt) or from an exported
    model or shared encoder file (.safetensors; models/pomona_shape_encoder.safetensors is the
    shipped one). -> a dict of what was loaded (the checkpoint's fields for a .pt)."""
    ck = M.read_checkpoint(pretrained)
    enc_sd = M.sub_state(ck["state_dict"], "shape_encoder.")
    if not enc_sd:
        raise SystemExit("%s: holds no shape_encoder.* tensors" % pretrained)
    net.shape_encoder.load_state_dict(enc_sd, strict=True)
    return ck


def fill_dropped_heads(state, n_layers):
    """An exported compact model keeps only the last layer's match assignment head (the others
    only supervise training). Give each dropped layer's head a copy of the last one's, in place,
    so such a model can start a fine-tune; returns the layers filled."""
    last = "match_assignment.%d." % (n_layers - 1)
    kept = {k[len(last):]: v for k, v in state.items() if k.startswith(last)}
    filled = []
    for li in range(n_layers - 1):
        pre = "match_assignment.%d." % li
        if kept and not any(k.startswith(pre) for k in state):
            state.update({pre + k: v.clone() for k, v in kept.items()})
            filled.append(li)
    return filled


def epoch_order(rng, tr, gap_power):
    """The training pairs of one epoch: a permutation, or, with gap_power > 0, as many pairs
    drawn with probability proportional to day_gap ** gap_power (long gaps, rare in a season's
    pairs and the hardest, are seen more often)."""
    if gap_power <= 0:
        return rng.permutation(len(tr))
    w = np.array([max(1, p["day_gap"]) ** gap_power for p in tr], np.float64)
    return rng.choice(len(tr), len(tr), p=w / w.sum())


def train(data_root, out, pretrained=None, ablation=None, epochs=200, minutes=35.0, batch=64,
          lr=1e-4, warmup=0.05, variants=4, seed=0, log=print, threads=None, command=None,
          dataset=None, cfg_overrides=None, aug=None, shape_cache=None, gap_power=0.0, init=None):
    """dataset: (captures, pairs) already loaded (data_root then only names the data in the
    checkpoint); cfg_overrides: model config changes (e.g. pos_mode "box"); aug: the matcher
    augmentation (data.MATCHER_AUG when None); shape_cache: (cache, half) of build_shape_cache
    made with the same encoder, reused instead of encoding the training clouds again.
    With out, the run saves its state after every epoch (resume.py, OUT.resume, and the shape
    cache as OUT.shapes) and the same call after a kill goes on from there; --minutes is the
    budget of all those runs together, and a larger one trains a finished run on.
    init: a matcher checkpoint (.pt or exported .safetensors) of the same config whose
    weights training starts from (fine-tuning on new data), recorded in the checkpoint."""
    threads = runtime_setup.setup(threads)
    aug = aug or data.MATCHER_AUG
    settings = {"data": os.path.abspath(data_root) if data_root else None, "pretrained": pretrained,
                "ablation": ablation, "epochs": epochs, "batch": batch, "lr": lr,
                "variants": variants, "seed": seed, "gap_power": gap_power, "aug": dict(aug),
                "cfg_overrides": cfg_overrides or {}, "init": init}
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    clock = resume.Clock()
    cfg = dict(M.DEFAULT_CONFIG)
    cfg.update(cfg_overrides or {})
    if ablation == "no-shape":
        cfg["use_shape"] = False
    elif ablation == "no-pos":
        cfg["use_pos"] = False
    elif ablation not in (None, "no-pretrain"):
        raise ValueError("unknown ablation %r" % ablation)
    net = M.FruitletMatcher(cfg)
    pre_info = None
    if cfg["use_shape"] and ablation != "no-pretrain":
        if not pretrained:
            raise ValueError("--pretrained is required unless --ablation no-shape|no-pretrain")
        ck = load_pretrained_encoder(net, pretrained)
        pre_info = {"path": os.path.abspath(pretrained), "val_loss": ck.get("val_loss"),
                    "steps": ck.get("steps"), "step_time_s": ck.get("step_time_s")}
    init_info = None
    if init:
        ick = M.read_checkpoint(init)
        init_info = {"path": os.path.abspath(init), "command": ick.get("command"), "data": ick.get("data"),
                     "budget_minutes": ick.get("budget_minutes"), "steps": ick.get("steps"), "init": ick.get("init")}
        own = {k: v for k, v in ick["state_dict"].items() if not k.startswith("shape_encoder.")}
        copied = fill_dropped_heads(own, cfg["n_layers"])
        if copied:
            log("train: %s holds only the last layer's match assignment; layers %s start as its copy"
                % (init, ", ".join(map(str, copied))))
        missing = [k for k in net.state_dict() if not k.startswith("shape_encoder.") and k not in own]
        if missing:
            raise SystemExit("%s: not a matcher of this config (no %s)" % (init, missing[0]))
        # A matcher of another positional input (the fruitlets' image boxes for 3-D scan boxes)
        # keeps every weight but those of another shape, which start fresh.
        mine = net.state_dict()
        fresh = sorted(k for k, v in own.items() if k in mine and v.shape != mine[k].shape)
        net.load_state_dict({k: v.float() for k, v in own.items() if k not in fresh}, strict=False)
        init_info["fresh"] = fresh
        log("train: matcher weights from %s%s" % (init, " (fresh: %s)" % ", ".join(fresh) if fresh else ""))
    caps, pairs = dataset if dataset is not None else data.load_dataset(data_root)
    tr = [p for p in pairs if p["split"] == "train"]
    va = [p for p in pairs if p["split"] == "val"] or tr[: max(1, len(tr) // 5)]
    settings["pairs"] = hashlib.sha1(json.dumps([(p["a"], p["b"], p["split"]) for p in pairs]).encode()).hexdigest()
    st = resume.load(out, settings)
    runs = st["runs"] + 1 if st else 1
    if st:
        clock = resume.Clock(st["elapsed_s"])
    log("train: %d train pairs, %d val pairs, ablation %s, %d threads%s" % (
        len(tr), len(va), ablation, threads, ", resuming at epoch %d" % st["epoch"] if st else ""))
    extra = None
    if aug.get("merge_p", 0.0) > 0 or aug.get("split_p", 0.0) > 0:
        extra = data.merge_split_clouds(caps, sorted({n for p in tr for n in (p["a"], p["b"])}), aug["min_points"])
    cache, half = (None, 1)
    if cfg["use_shape"]:
        shapes = out + ".shapes" if out else None
        if st and shapes and os.path.exists(shapes):
            cache, half = torch.load(shapes)
        else:
            cache, half = shape_cache or build_shape_cache(net, caps, tr, variants, rng, log, extra)
            if shapes:
                torch.save((cache, half), shapes + ".tmp")
                os.replace(shapes + ".tmp", shapes)
        net.shape_encoder.requires_grad_(False)
    val_batches = E.prepare_views(net, caps, va, cfg)
    params = [p for n, p in net.named_parameters() if not n.startswith("shape_encoder.")]
    opt = torch.optim.Adam(params, lr=lr)
    pb = data.PairBatcher(caps, tr, cfg["max_tokens"], cfg["pos_mode"], aug, extra, cfg.get("pos_norm", "none"))
    steps_per_epoch = max(1, math.ceil(len(tr) / batch))
    total = epochs * steps_per_epoch
    # --minutes covers the whole training: what the shape cache and the validation set-up took
    # comes off the training loop's budget
    setup_s = st["setup_s"] if st else clock.elapsed()
    budget = max(60.0, minutes * 60.0 - setup_s)  # a resumed run may be given a longer budget
    loop = resume.Clock(st["loop_s"] if st else 0.0)
    best = {"f1": -1.0}
    hist = []
    step, epoch, frac = 0, 0, 0.0
    times = {"sample": [], "step": []}
    if st:
        net.load_state_dict(st["net"])
        opt.load_state_dict(st["opt"])
        resume.set_rng_state(rng, st["rng"])
        best, hist, step, epoch, times = st["best"], st["hist"], st["step"], st["epoch"], st["times"]

    def shape_of(key, flip):
        return cache[key][int(rng.integers(half)) + (half if flip else 0)]

    while frac < 1.0:
        net.train()
        order = epoch_order(rng, tr, gap_power)
        losses = []
        for s in range(steps_per_epoch):
            frac = max(step / total, loop.elapsed() / budget)
            if frac >= 1.0:
                break
            cur = lr * (frac / warmup if frac < warmup else max(0.0, (1.0 - frac) / (1.0 - warmup)))
            for g in opt.param_groups:
                g["lr"] = cur
            ta = time.time()
            idx = order[s * batch:(s + 1) * batch]
            if len(idx) < batch:   # top up the last batch of an epoch
                idx = np.concatenate([idx, rng.integers(len(tr), size=batch - len(idx))])
            b = E.collate([pb.sample(rng, tr[i], True) for i in idx], cfg, shape_of)
            tb = time.time()
            outs = net(b["shape"], b["corners"], b["counts"])
            loss = M.match_loss(outs, b["m0"], b["m1"])
            opt.zero_grad()
            loss.backward()
            opt.step()
            times["sample"].append(tb - ta)
            times["step"].append(time.time() - tb)
            losses.append(float(loss))
            step += 1
        if not losses:
            break
        epoch += 1
        cands = E.view_candidates(net, val_batches, cfg)
        th, m = E.best_threshold(cands, val_batches[0])
        hist.append({"epoch": epoch, "step": step, "loss": float(np.mean(losses)) if losses else None,
                     "val_f1": m["mean"]["f1"], "threshold": th, "elapsed_s": loop.elapsed()})
        log("epoch %d step %d lr %.1e loss %.4f | val F1 %.2f (P %.2f R %.2f) @ %g | sample %.3fs step %.3fs | %.0fs" % (
            epoch, step, cur, hist[-1]["loss"] or float("nan"), 100 * m["mean"]["f1"],
            100 * m["mean"]["precision"], 100 * m["mean"]["recall"], th,
            np.mean(times["sample"][-steps_per_epoch:]), np.mean(times["step"][-steps_per_epoch:]),
            loop.elapsed()))
        if m["mean"]["f1"] > best["f1"]:
            best = {"f1": m["mean"]["f1"], "threshold": th, "metrics": m, "epoch": epoch,
                    "state_dict": {k: v.detach().clone() for k, v in net.state_dict().items()}}
        if out:
            resume.save(out, {"settings": settings, "net": net.state_dict(), "opt": opt.state_dict(),
                              "rng": resume.rng_state(rng), "best": best, "hist": hist, "step": step,
                              "epoch": epoch, "times": times, "elapsed_s": clock.elapsed(),
                              "loop_s": loop.elapsed(), "setup_s": setup_s, "runs": runs})
    if st and step == st["step"]:
        runs = st["runs"]  # a finished run called again (to export it) trained nothing
    ck = {"config": cfg, "state_dict": best["state_dict"], "threshold": best["threshold"],
          "val_metrics": best["metrics"], "best_epoch": best["epoch"], "epochs_run": epoch,
          "steps": step, "history": hist, "ablation": ablation, "pretrained": pre_info,
          "data": os.path.abspath(data_root), "n_train_pairs": len(tr), "n_val_pairs": len(va),
          "batch": batch, "lr": lr, "variants": 2 * half, "threads": threads,
          "step_time_s": float(np.mean(times["step"])) if times["step"] else None,
          "sample_time_s": float(np.mean(times["sample"])) if times["sample"] else None,
          "wall_s": clock.elapsed(), "budget_minutes": minutes, "gap_power": gap_power,
          "aug": dict(aug), "runs": runs, "init": init_info,
          "date": datetime.datetime.now().isoformat(timespec="seconds"),
          "command": command or " ".join(sys.argv)}
    if out:
        os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
        torch.save(ck, out + ".tmp")
        os.replace(out + ".tmp", out)
    log("train done: best val mean F1 %.2f @ threshold %g (epoch %d of %d), %.0fs" % (
        100 * best["f1"], best["threshold"], best["epoch"], epoch, clock.elapsed()))
    return ck


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True)
    ap.add_argument("--pretrained", default=None)
    ap.add_argument("--out", default="tools/train/runs/matcher.pt")
    ap.add_argument("--ablation", choices=["no-shape", "no-pos", "no-pretrain"], default=None)
    ap.add_argument("--epochs", type=int, default=200)
    ap.add_argument("--minutes", type=float, default=35.0)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--lr", type=float, default=1e-4)
    ap.add_argument("--variants", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--init", default=None, help="matcher checkpoint to start from (fine-tuning)")
    ap.add_argument("--gap-power", type=float, default=0.0,
                    help="draw training pairs with probability ~ day_gap ** P (0: every pair once an epoch)")
    ap.add_argument("--growth", type=float, default=0.0,
                    help="grow one image's fruitlets by U(1, 1 + G) about their centroids (data.MATCHER_AUG growth)")
    a = ap.parse_args()
    train(a.data, a.out, a.pretrained, a.ablation, a.epochs, a.minutes, a.batch, a.lr,
          variants=a.variants, seed=a.seed, threads=a.threads, gap_power=a.gap_power,
          aug=dict(data.MATCHER_AUG, growth=a.growth), init=a.init,
          command="/usr/bin/python3 " + " ".join(sys.argv))


if __name__ == "__main__":
    main()
