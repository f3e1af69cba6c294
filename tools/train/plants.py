"""The plant model (models/pomona_plants.safetensors) from one command: organ pre-training,
the leave-one-species-out measure, and the shipped model trained on both species.

    pomona import-trackplant ../shared/data/trackplant3d --out TP
    /usr/bin/python3 tools/train/plants.py --data TP --work runs/plants \\
        --out models/pomona_plants.safetensors [--pretrain-minutes 6] [--matcher-minutes 8] \\
        [--ship-minutes 10] [--threads 1]

Stages, each resumable (resume.py) and skipped when its output exists, so the command given
again after a kill goes on where it stopped:
1. WORK/pre_<S>.pt for S in maize, tomato, both: the shipped fruitlet shape encoder
   (models/pomona_shape_encoder.safetensors) fine-tuned by the paper's decoder pre-training
   (pretrain.py) on the organ clouds of S's scans (S's val-split plants for the validation loss).
2. WORK/loso_<X>_to_<Y>.json: a matcher trained on species X only (pairs 1-3 days apart, X's
   val-split plants choose the threshold) on pre_X, tested on every species-Y pair 2 days apart,
   each scan turned by U(-20, 20) deg about the vertical, 10 runs (the paper's Pheno4D protocol,
   trackplant.py's test_runs); no Y scan is seen before the test. Matches are CFG's "optimal"
   assignment (model.assign_matches) on the log assignment averaged over CFG's three views
   (MODEL.md 7); a checkpoint trained under other inference settings (an earlier run's) gets its
   threshold chosen afresh on its val pairs (rethreshold).
3. --out: a matcher on both species (every plant but the val-split ones, which choose the
   threshold) on pre_both, exported with its golden file; the model card holds the LOSO results,
   the budgets and steps of every stage and the command.
The augmentation is the fruitlet matcher's plus what scans of other plants need: rotation about
the vertical (+-20 deg, the test rotation), scale, point density, organ dropout, growth, and
organs merging and splitting (data.merge_split), and the whole pair scaled by a factor in
[1/4, 4] (maize plants here are ~3x the size of tomato plants: rms radius 0.46 m against 0.16)."""
import argparse
import json
import math
import os
import sys
import time

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import data  # noqa: E402
import evaluate as E  # noqa: E402
import export as X  # noqa: E402
import model as M  # noqa: E402
import pretrain as P  # noqa: E402
import train as T  # noqa: E402
import trackplant as TP  # noqa: E402

SPECIES = ("maize", "tomato")
AUG = dict(data.MATCHER_AUG, z_rot_deg=TP.TEST_ROT_DEG, cluster_scale=0.2, fruit_scale=0.15,
           keep_min=0.4, drop_fruitlet_p=0.5, growth=0.2, merge_p=0.15, split_p=0.15,
           pair_log_scale=math.log(4.0))
# assignment "optimal": the one-to-one assignment of largest total log assignment rather than
# the mutual argmax (model.assign_matches): on the other species' scans it keeps the pairs a
# mutual argmax loses to a neighbour (recall 80 -> 88-90 % at the same precision).
# view_rotations_deg: each pair matched as seen from three headings (both scans turned about
# the vertical by -10, 0 and 10 deg), the log assignments averaged before the assignment: the
# shape encoder sees voxels in the scan's own axes, so its descriptors of a turned organ differ.
CFG = {"pos_mode": "box", "pos_norm": "image_rms", "pos_scale": 1.0, "assignment": "optimal",
       "view_rotations_deg": [-10.0, 0.0, 10.0]}
TEST_TIME = ("assignment", "view_rotations_deg")  # CFG keys that change inference only, not training
GAPS_TRAIN = (1, 2, 3)
ENCODER = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "models",
                       "pomona_shape_encoder.safetensors")


def of_species(name, species):
    return any(name.startswith(s) for s in (SPECIES if species == "both" else (species,)))


def subset(pairs, species, gaps=None):
    return [p for p in pairs if of_species(p["a"], species) and (gaps is None or p["day_gap"] in gaps)]


def organ_clouds(caps, pairs, species):
    """(train, val) organ clouds of a species' scans; val: the importer's val-split plants."""
    out = {"train": [], "val": []}
    split_of = {n: p["split"] for p in subset(pairs, species) for n in (p["a"], p["b"])}
    for n in sorted(split_of):
        out["val" if split_of[n] == "val" else "train"] += [f.points for f in caps[n].fruitlets]
    return out["train"], out["val"]


def matcher_pairs(pairs, species):
    """Training pairs of a species (gaps 1-3): the val-split plants' pairs stay "val"."""
    return [dict(p, split="val" if p["split"] == "val" else "train") for p in subset(pairs, species, GAPS_TRAIN)]


def rethreshold(ck, ck_path, caps, pairs, species):
    """A checkpoint trained under other inference settings (TEST_TIME: the assignment rule, the
    views): its threshold chosen afresh on its own validation pairs (the species' val-split
    plants) under CFG's (weights and epoch unchanged), saved in place."""
    want = {k: CFG[k] for k in TEST_TIME}
    had = {"assignment": M.assignment_of(ck["config"]), "view_rotations_deg": M.views_of(ck["config"])}
    if had == {"assignment": want["assignment"], "view_rotations_deg": M.views_of(want)}:
        return ck
    val_pairs = [p for p in matcher_pairs(pairs, species) if p["split"] == "val"]
    net = X.model_from_checkpoint(ck)
    cfg = dict(ck["config"], **want)
    batches = E.prepare_views(net, caps, val_pairs, cfg)
    th, m = E.best_threshold(E.view_candidates(net, batches, cfg), batches[0])
    ck = dict(ck, config=cfg, threshold=th, val_metrics=m,
              rethreshold={"from": ck["threshold"], "from_settings": had, "settings": want,
                           "val_pairs": len(val_pairs),
                           "note": "weights and epoch chosen under the earlier settings; threshold chosen afresh"})
    torch.save(ck, ck_path + ".tmp")
    os.replace(ck_path + ".tmp", ck_path)
    print("%s: threshold %g under %s (val mean F1 %.1f)" % (
        os.path.basename(ck_path), th, want, 100 * m["mean"]["f1"]), flush=True)
    return ck


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="output of pomona import-trackplant")
    ap.add_argument("--work", required=True)
    ap.add_argument("--out", default=None)
    ap.add_argument("--encoder", default=ENCODER, help="shape encoder the organ pre-training starts from")
    ap.add_argument("--pretrain-minutes", type=float, default=6.0)
    ap.add_argument("--pretrain-lr", type=float, default=3e-4)
    ap.add_argument("--matcher-minutes", type=float, default=8.0)
    ap.add_argument("--ship-minutes", type=float, default=10.0)
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--epochs", type=int, default=100000, help="a cap; the minutes end training first")
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--gap", type=int, default=2)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-pretrain", action="store_true", help="use --encoder as it is (no organ pre-training)")
    ap.add_argument("--only", choices=["loso", "ship"], default=None)
    ap.add_argument("--init", default=None,
                    help="matcher every stage starts from (its shape encoder is replaced by the stage's), e.g. "
                         "the fruitlet matcher's training checkpoint (fruitlets.py WORK/matcher.pt): its association "
                         "fine-tuned on scans")
    ap.add_argument("--lr", type=float, default=1e-4)
    ap.add_argument("--ablation", choices=["no-shape"], default=None,
                    help="no-shape: the matcher on the positional descriptor alone (no encoder, no pre-training)")
    a = ap.parse_args()
    t0 = time.time()
    os.makedirs(a.work, exist_ok=True)
    caps, pairs = TP.load(a.data, "")  # every species
    stages = {}

    def encoder_for(species):
        if a.no_pretrain:
            return os.path.abspath(a.encoder)
        out = os.path.join(a.work, "pre_%s.pt" % species)
        if not os.path.exists(out) or os.path.exists(out + ".resume"):
            ck = P.pretrain(a.data, out, minutes=a.pretrain_minutes, lr=a.pretrain_lr, seed=a.seed,
                            threads=a.threads, init=os.path.abspath(a.encoder),
                            clouds=organ_clouds(caps, pairs, species), eval_every=25)
        else:
            ck = torch.load(out)
        stages["pretrain_" + species] = {"steps": ck["steps"], "val_loss": ck["val_loss"],
                                         "budget_minutes": a.pretrain_minutes, "wall_s": ck.get("wall_s")}
        return out

    def matcher(species, out, minutes):
        pretrained = None if a.ablation == "no-shape" else encoder_for(species)
        return T.train(a.data, out, pretrained=pretrained, ablation=a.ablation, minutes=minutes, epochs=a.epochs,
                       threads=a.threads,
                       batch=a.batch, seed=a.seed, dataset=(caps, matcher_pairs(pairs, species)),
                       cfg_overrides=CFG, aug=AUG, command="/usr/bin/python3 " + " ".join(sys.argv),
                       init=os.path.abspath(a.init) if a.init else None, lr=a.lr)

    loso = {}
    if a.only != "ship":
        for src, dst in (("maize", "tomato"), ("tomato", "maize")):
            res = os.path.join(a.work, "loso_%s_to_%s.json" % (src, dst))
            if not os.path.exists(res):
                ck_path = os.path.join(a.work, "matcher_%s.pt" % src)
                ck = torch.load(ck_path) if os.path.exists(ck_path) and not os.path.exists(ck_path + ".resume") \
                    else matcher(src, ck_path, a.matcher_minutes)
                ck = rethreshold(ck, ck_path, caps, pairs, src)
                net = X.model_from_checkpoint(ck)
                test = [dict(p, split="test") for p in subset(pairs, dst) if p["day_gap"] == a.gap]
                runs = TP.test_runs(net, ck["config"], ck["threshold"], caps, test, a.runs, a.seed + 1000)
                r = np.array(runs)
                out = {"train": src, "test": dst, "test_pairs": len(test), "runs": a.runs, "gap": a.gap,
                       "train_pairs": ck["n_train_pairs"], "steps": ck["steps"], "threshold": ck["threshold"],
                       "budget_minutes": a.matcher_minutes,
                       "precision": [float(r[:, 0].mean()), float(r[:, 0].std())],
                       "recall": [float(r[:, 1].mean()), float(r[:, 1].std())],
                       "f1": [float(r[:, 2].mean()), float(r[:, 2].std())]}
                with open(res + ".tmp", "w") as f:
                    json.dump(out, f, indent=1)
                os.replace(res + ".tmp", res)
            with open(res) as f:
                loso["%s_to_%s" % (src, dst)] = json.load(f)
            r = loso["%s_to_%s" % (src, dst)]
            print("leave-one-species-out, train %s -> test %s: %d pairs x %d runs: P %.1f (%.1f) R %.1f (%.1f) "
                  "F1 %.1f (%.1f)" % (src, dst, r["test_pairs"], r["runs"], 100 * r["precision"][0],
                                      100 * r["precision"][1], 100 * r["recall"][0], 100 * r["recall"][1],
                                      100 * r["f1"][0], 100 * r["f1"][1]), flush=True)
    if a.out and a.only != "loso":
        ck_path = os.path.join(a.work, "matcher_both.pt")
        ck = torch.load(ck_path) if os.path.exists(ck_path) and not os.path.exists(ck_path + ".resume") \
            else matcher("both", ck_path, a.ship_minutes)
        ck = rethreshold(ck, ck_path, caps, pairs, "both")
        ck["data"] = ("TrackPlant3D maize and tomato (every plant; the val-split plants choose the threshold), "
                      "pomona import-trackplant (metres, centred per scan)")
        ck["test"] = {"leave_one_species_out": loso, "stages": stages,
                      "protocol": ("train on one species, test on every scan pair %d days apart of the other, "
                                   "each scan rotated U(-20, 20) deg about z, %d runs; mean / sd over runs of the "
                                   "mean per-pair metrics" % (a.gap, a.runs)),
                      "augmentation": AUG}
        tmp = a.out + ".ckpt.tmp"
        torch.save(ck, tmp)
        X.export(tmp, a.out, command="/usr/bin/python3 " + " ".join(sys.argv))
        os.remove(tmp)
        TP.write_golden(a.out, caps, [p for p in pairs if p["day_gap"] == a.gap])
        import shrink_models
        shrink_models.shrink(os.path.dirname(os.path.abspath(a.out)), only=[os.path.basename(a.out)])
        print("wrote %s and its golden file (%.0f s)" % (a.out, time.time() - t0))


if __name__ == "__main__":
    main()
