"""Shape encoder-decoder pre-training (paper Sec. III-B, III-E).

    /usr/bin/python3 tools/train/pretrain.py --data DATASET --out tools/train/runs/pretrain.pt \
        --minutes 15

Fruitlet clouds of the train-split captures, shape augmentation (data.augment_shape), batch 64,
Adam, lr 1e-3 x0.1 at 25/50/75 % of the run (the paper's "every 50 of 200 epochs", scaled to
the budget). The run ends at --steps or --minutes, whichever comes first; progress (and so the
schedule) is max(step/steps, elapsed/minutes). The checkpoint with the lowest validation
reconstruction loss (val-split fruitlets, no augmentation) is kept."""
import argparse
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
import model as M  # noqa: E402


def fruitlet_clouds(caps, pairs, split):
    names = sorted({n for p in pairs if p["split"] == split for n in (p["a"], p["b"])})
    return [f.points for n in names for f in caps[n].fruitlets]


def step_loss(enc, dec, clouds):
    x = M.voxelize(clouds)
    d, coarse = enc(x, len(clouds))
    levels, _ = dec(d, coarse, M.target_keys_for(x))
    return M.decoder_loss(levels)


def val_loss(enc, dec, clouds, batch):
    enc.eval()
    dec.eval()
    tot, n = 0.0, 0
    with torch.no_grad():
        for i in range(0, len(clouds), batch):
            part = clouds[i:i + batch]
            l, _ = step_loss(enc, dec, part)
            tot += float(l) * len(part)
            n += len(part)
    enc.train()
    dec.train()
    return tot / max(n, 1)


def pretrain(data_root, out, steps=10 ** 9, minutes=15.0, batch=64, lr=1e-3, seed=0,
             eval_every=50, n_val=128, log=print, threads=None, init=None, clouds=None):
    """init: a shape encoder to start from (a pretrain.py checkpoint or a .safetensors model /
    encoder file), e.g. the fruitlet encoder fine-tuned on organ scans; the decoder starts
    fresh unless init is a checkpoint that has one. With out, the state is saved at every
    validation (resume.py): the same call after a kill goes on from there, and --minutes is
    the budget of all the runs together. clouds: (train, val) lists of point arrays to use
    instead of the data root's train / val fruitlets (data_root then only names them)."""
    runtime_setup.setup(threads)
    settings = {"data": os.path.abspath(data_root), "batch": batch, "lr": lr, "seed": seed, "init": init}
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    if clouds is None:
        caps, pairs = data.load_dataset(data_root)
        train = fruitlet_clouds(caps, pairs, "train")
        val = fruitlet_clouds(caps, pairs, "val")
    else:
        train, val = clouds
        settings["clouds"] = (len(train), len(val))
    st = resume.load(out, settings) if out else None
    if not val:
        val = train[: max(1, len(train) // 10)]
    val = [val[i] for i in np.random.default_rng(1).permutation(len(val))[:n_val]]
    log("pretrain: %d train fruitlets, %d val fruitlets" % (len(train), len(val)))
    cfg = dict(M.DEFAULT_CONFIG)
    enc = M.ShapeEncoder(cfg["encoder_channels"])
    dec = M.ShapeDecoder(cfg["shape_dim"], cfg["decoder_channels"])
    if init:
        sd = M.read_checkpoint(init)["state_dict"]
        enc.load_state_dict(M.sub_state(sd, "shape_encoder."))
        dsd = M.sub_state(sd, "shape_decoder.")
        if dsd:
            dec.load_state_dict(dsd)
    opt = torch.optim.Adam(list(enc.parameters()) + list(dec.parameters()), lr=lr)
    clock = resume.Clock(st["elapsed_s"] if st else 0.0)
    t0 = time.time()
    best = (math.inf, None)
    hist = []
    step = 0
    order = rng.permutation(len(train))
    pos = 0
    budget = minutes * 60.0
    step_times = []
    if st:
        enc.load_state_dict(st["enc"])
        dec.load_state_dict(st["dec"])
        opt.load_state_dict(st["opt"])
        resume.set_rng_state(rng, st["rng"])
        best, hist, step, order, pos, step_times = st["best"], st["hist"], st["step"], st["order"], st["pos"], st["step_times"]
        log("pretrain: resuming at step %d (%.0f s of %.0f done)" % (step, clock.elapsed(), budget))
    while True:
        frac = max(step / steps, clock.elapsed() / budget)
        if frac >= 1.0:
            break
        cur = lr * (0.1 ** min(3, int(4 * frac)))
        for g in opt.param_groups:
            g["lr"] = cur
        if pos + batch > len(order):
            order, pos = rng.permutation(len(train)), 0
        idx = order[pos:pos + batch]
        pos += batch
        clouds = [data.augment_shape(rng, train[i]) for i in idx]
        ts = time.time()
        loss, parts = step_loss(enc, dec, clouds)
        opt.zero_grad()
        loss.backward()
        opt.step()
        step_times.append(time.time() - ts)
        step += 1
        hist.append(float(loss))
        if step % eval_every == 0 or step == 1:
            vl = val_loss(enc, dec, val, batch)
            log("step %d lr %.0e loss %.4f levels %s val %.4f step %.2fs elapsed %.0fs" % (
                step, cur, float(loss), ["%.3f" % p for p in parts], vl,
                float(np.mean(step_times[-eval_every:])), time.time() - t0))
            if vl < best[0]:
                best = (vl, {k: v.detach().clone() for k, v in
                             list(("shape_encoder." + k, v) for k, v in enc.state_dict().items()) +
                             list(("shape_decoder." + k, v) for k, v in dec.state_dict().items())})
            if out:
                resume.save(out, {"settings": settings, "enc": enc.state_dict(), "dec": dec.state_dict(),
                                  "opt": opt.state_dict(), "rng": resume.rng_state(rng), "best": best,
                                  "hist": hist, "step": step, "order": order, "pos": pos,
                                  "step_times": step_times, "elapsed_s": clock.elapsed()})
    vl = val_loss(enc, dec, val, batch)
    if vl < best[0] or best[1] is None:
        best = (vl, {k: v.detach().clone() for k, v in
                     list(("shape_encoder." + k, v) for k, v in enc.state_dict().items()) +
                     list(("shape_decoder." + k, v) for k, v in dec.state_dict().items())})
    ck = {"state_dict": best[1], "config": cfg, "val_loss": best[0], "steps": step,
          "train_loss": hist, "step_time_s": float(np.mean(step_times)) if step_times else None,
          "batch": batch, "data": os.path.abspath(data_root), "init": init, "budget_minutes": minutes,
          "wall_s": clock.elapsed()}
    if out:
        os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
        torch.save(ck, out + ".tmp")
        os.replace(out + ".tmp", out)
    log("pretrain done: %d steps, best val %.4f, mean step %.2fs, %.0fs" % (
        step, best[0], ck["step_time_s"] or 0, clock.elapsed()))
    return ck


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True)
    ap.add_argument("--out", default="tools/train/runs/pretrain.pt")
    ap.add_argument("--steps", type=int, default=10 ** 9)
    ap.add_argument("--minutes", type=float, default=15.0)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--eval-every", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--init", default=None, help="start from this shape encoder (.pt checkpoint or .safetensors)")
    a = ap.parse_args()
    pretrain(a.data, a.out, a.steps, a.minutes, a.batch, a.lr, a.seed, a.eval_every, threads=a.threads, init=a.init)


if __name__ == "__main__":
    main()
