"""Organ association on TrackPlant3D laser scans, run the way the paper ran Pheno4D (Sec. IV-E):
scans two days apart, leave-one-plant-out folds, each test scan rotated by a random angle in
+-20 deg about the vertical axis, 10 test runs per fold, mean and standard deviation of the
per-pair precision / recall / F1 over all folds and runs. The positional descriptor uses the
full PCA box ("box" mode) instead of the median-z corners.

    pomona import-trackplant ../shared/data/trackplant3d --out TP
    /usr/bin/python3 tools/train/trackplant.py --data TP --species maize \\
        --pretrained tools/train/runs/pretrain.pt --minutes-per-fold 2 --ship-minutes 4 \\
        --out runs/pomona_trackplant_maize.safetensors --json runs/trackplant_maize.json

The shape encoder is the fruitlet pre-trained one, frozen (organ clouds are PCA-normalised to
unit size like fruitlets); the matcher is trained per fold on the other plants' pairs with day
gaps 1 to 3 and the z-rotation augmentation. The shipped model is trained on every plant of the
species. `pomona import-trackplant` stores the scans in metres (the source is in centimetres),
centred per scan as the stereo extraction centres each image, so the matcher augmentation's
metre-sized noise applies and the C++ runtime sees what training saw. A golden file of four
test pairs goes beside the shipped model (device parity: ctest -R MatcherMatchesShippedGolden).
Scans with more than max_tokens (12) organs keep the 12 largest, as inference does."""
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
import train as T  # noqa: E402

TEST_ROT_DEG = 20.0  # the paper's test rotation about z; training augments by the same
AUG = dict(data.MATCHER_AUG, z_rot_deg=TEST_ROT_DEG)


def plant_of(name):
    """maize_control_plant1_D00 -> maize_control_plant1."""
    return name.rsplit("_D", 1)[0]


def load(root, species):
    caps, pairs = data.load_dataset(root)
    pairs = [p for p in pairs if p["a"].startswith(species)]  # maize_..., tomato1_..., tomato2_...
    used = {n for p in pairs for n in (p["a"], p["b"])}
    if used:
        some = np.concatenate([f.points for f in caps[min(used)].fruitlets])
        if np.abs(some).max() > 5.0:
            raise SystemExit("%s: clouds are not in metres; re-import with this version of pomona import-trackplant" % root)
    return {n: caps[n] for n in used}, pairs


def rotated(caps, names, rng, max_deg):
    """Copies of the named captures, each turned about z through its centre by U(-max, max)."""
    out = dict(caps)
    for n in names:
        R = data.z_rotation(math.radians(rng.uniform(-max_deg, max_deg)))
        c = caps[n]
        out[n] = data.Capture(n, [data.Fruitlet(f.mask_id, f.points @ R.T, f.fruitlet_id) for f in c.fruitlets],
                              c.detections, c.labels)
    return out


def with_split(pairs, test_plant, gaps_train, gap_test):
    out = []
    for p in pairs:
        q = dict(p)
        if plant_of(p["a"]) == test_plant:
            if p["day_gap"] != gap_test:
                continue
            q["split"] = "test"
        else:
            if p["day_gap"] not in gaps_train:
                continue
            q["split"] = "train"
        out.append(q)
    return out


def test_runs(net, cfg, threshold, caps, test_pairs, runs, seed):
    """Per run: mean per-pair P, R, F1 over the test pairs, each scan rotated afresh."""
    rng = np.random.default_rng(seed)
    names = sorted({n for p in test_pairs for n in (p["a"], p["b"])})
    res = []
    net.eval()
    for _ in range(runs):
        rc = rotated(caps, names, rng, TEST_ROT_DEG)
        batches = E.prepare_views(net, rc, test_pairs, cfg)
        with torch.no_grad():
            cands = E.view_candidates(net, batches, cfg)
        m = E.metrics(cands, batches[0], threshold)["mean"]
        res.append((m["precision"], m["recall"], m["f1"]))
    return res


def write_golden(model_path, caps, pairs, n_pairs=4):
    """Golden inputs / outputs of the exported model on n_pairs scan pairs, beside the model."""
    net, cfg, card = E.load_exported(model_path)
    g, meta = X.build_golden(net, None, caps, pairs, cfg, card["threshold"], n_pairs)
    X.safetensors_io.save(X.golden_path(model_path), g, meta)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="output of pomona import-trackplant")
    ap.add_argument("--species", required=True, choices=["maize", "tomato"])
    ap.add_argument("--pretrained", required=True)
    ap.add_argument("--minutes-per-fold", type=float, default=2.0)
    ap.add_argument("--ship-minutes", type=float, default=4.0)
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--batch", type=int, default=16, help="pairs per step (few pairs per plant: many small steps)")
    ap.add_argument("--gap", type=int, default=2)
    ap.add_argument("--out", default=None, help="exported model trained on every plant")
    ap.add_argument("--json", default=None)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-compact", dest="compact", action="store_false",
                    help="keep the exported fp32 file (default: tools/train/shrink_models.py's form)")
    a = ap.parse_args()
    t0 = time.time()
    caps, pairs = load(a.data, a.species)
    plants = sorted({plant_of(p["a"]) for p in pairs})
    gaps_train = (1, 2, 3)
    cfg_over = {"pos_mode": "box"}
    # One shape cache for every fold: the frozen encoder sees each training cloud the same way.
    enc = T.M.FruitletMatcher(dict(T.M.DEFAULT_CONFIG, **cfg_over))
    T.load_pretrained_encoder(enc, a.pretrained)
    cache = T.build_shape_cache(enc, caps, pairs, 4, np.random.default_rng(a.seed), print)
    folds = []
    for k, plant in enumerate(plants):
        fp = with_split(pairs, plant, gaps_train, a.gap)
        test = [p for p in fp if p["split"] == "test"]
        train_pairs = [p for p in fp if p["split"] == "train"]
        if not test or not train_pairs:
            print("fold %s: skipped (%d test, %d train pairs)" % (plant, len(test), len(train_pairs)))
            continue
        ck = T.train(a.data, None, pretrained=a.pretrained, minutes=a.minutes_per_fold, threads=a.threads, batch=a.batch,
                     seed=a.seed + k, dataset=(caps, train_pairs), cfg_overrides=cfg_over, aug=AUG,
                     shape_cache=cache, log=lambda s: None)
        net = X.model_from_checkpoint(ck)
        runs = test_runs(net, ck["config"], ck["threshold"], caps, test, a.runs, a.seed + 1000 + k)
        f1 = [r[2] for r in runs]
        print("fold %-26s %3d test pairs, %3d train pairs, %d steps: F1 %.1f (sd %.1f over %d runs)" % (
            plant, len(test), len(train_pairs), ck["steps"], 100 * np.mean(f1), 100 * np.std(f1), len(runs)),
            flush=True)
        folds.append({"plant": plant, "test_pairs": len(test), "train_pairs": len(train_pairs),
                      "steps": ck["steps"], "threshold": ck["threshold"], "runs": runs})
    allr = np.array([r for f in folds for r in f["runs"]])
    summary = {"species": a.species, "folds": len(folds), "runs_per_fold": a.runs, "gap": a.gap,
               "precision": [float(allr[:, 0].mean()), float(allr[:, 0].std())],
               "recall": [float(allr[:, 1].mean()), float(allr[:, 1].std())],
               "f1": [float(allr[:, 2].mean()), float(allr[:, 2].std())],
               "minutes_per_fold": a.minutes_per_fold, "fold_results": folds}
    print("%s: %d folds x %d runs: P %.1f (sd %.1f)  R %.1f (sd %.1f)  F1 %.1f (sd %.1f)" % (
        a.species, len(folds), a.runs, 100 * summary["precision"][0], 100 * summary["precision"][1],
        100 * summary["recall"][0], 100 * summary["recall"][1], 100 * summary["f1"][0], 100 * summary["f1"][1]))
    if a.out:
        all_pairs = [dict(p, split="train") for p in pairs if p["day_gap"] in gaps_train]
        ck = T.train(a.data, None, pretrained=a.pretrained, minutes=a.ship_minutes, threads=a.threads, batch=a.batch,
                     seed=a.seed,
                     dataset=(caps, all_pairs), cfg_overrides=cfg_over, aug=AUG, shape_cache=cache,
                     log=lambda s: None)
        ck["data"] = "TrackPlant3D %s (every plant), pomona import-trackplant (metres, centred per scan)" % a.species
        ck["test"] = {k: v for k, v in summary.items() if k != "fold_results"}
        ck["test"]["protocol"] = ("leave-one-plant-out, day gap %d, each test scan rotated U(-20, 20) deg about z, "
                                  "mean / sd over folds x runs of the mean per-pair metrics" % a.gap)
        tmp = a.out + ".ckpt.tmp"
        torch.save(ck, tmp)
        X.export(tmp, a.out)
        os.remove(tmp)
        write_golden(a.out, caps, [p for p in pairs if p["day_gap"] == a.gap])
        if a.compact:
            import shrink_models
            shrink_models.shrink(os.path.dirname(os.path.abspath(a.out)), only=[os.path.basename(a.out)])
        print("wrote %s and its golden file" % a.out)
    summary["wall_s"] = time.time() - t0
    if a.json:
        os.makedirs(os.path.dirname(os.path.abspath(a.json)), exist_ok=True)
        with open(a.json + ".tmp", "w") as f:
            json.dump(summary, f, indent=1)
        os.replace(a.json + ".tmp", a.json)


if __name__ == "__main__":
    main()
