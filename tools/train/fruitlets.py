"""The fruitlet association model (models/pomona_assoc.safetensors) from one command: data
generation, extraction, shape pre-training (or the shipped encoder), matcher training, export.

    /usr/bin/python3 tools/train/fruitlets.py --work runs/fruitlets --out models/pomona_assoc.safetensors \\
        [--orchard default] [--orchard 424242:60] [--orchard 9101:10] [--matcher-minutes 55] \\
        [--pretrain-minutes 0] [--gap-power 1] [--growth 0.25] [--threads 1] [--pomona build/pomona]
        [--init MATCHER.pt --lr 5e-5]   (fine-tune a trained matcher on a larger mix)

Stages, each skipped when its output exists and the training ones resumable (resume.py), so
the same command after a kill goes on where it stopped:
1. WORK/<orchard>: `pomona synth` (default: the calibrated default orchard, 166 clusters, seed 1;
   SEED:CLUSTERS another draw) and `pomona extract-dataset`; then the images and disparity files
   are removed (training reads the clouds and labels) unless --keep-images.
2. WORK/mix: the orchards merged (merge_datasets.py). The default orchard keeps its
   train / val / test split (its test split is README's default figure); every other orchard
   gives its train and test clusters to training and its val clusters to the threshold choice.
   Never pass the evaluation seeds of tools/orchard_figures.py (5501-5503).
3. WORK/pretrain.pt when --pretrain-minutes > 0 (pretrain.py on the mix); otherwise the shipped
   frozen encoder models/pomona_shape_encoder.safetensors, so the new model shares that file.
4. WORK/matcher.pt (train.py on the mix: pairs drawn ~ day_gap ** --gap-power, --growth).
5. --out with its golden file (export.py, compact), the card naming this command and budget."""
import argparse
import json
import os
import subprocess
import sys

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import data  # noqa: E402
import export as X  # noqa: E402
import pretrain as P  # noqa: E402
import train as T  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ENCODER = os.path.join(HERE, "..", "..", "models", "pomona_shape_encoder.safetensors")
EVAL_SEEDS = {5501, 5502, 5503}
ORCHARDS = ["default", "424242:60", "9101:10"]  # what the shipped model was trained on


def run(cmd):
    print("+ " + " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True)


def orchard(pomona, work, spec, keep_images=False):
    name = "default" if spec == "default" else "s" + spec.replace(":", "_c")
    d = os.path.join(work, name)
    if not os.path.exists(os.path.join(d, "pairs.json")):
        cmd = [pomona, "synth", "--out", d, "--force"]
        if spec != "default":
            seed, clusters = spec.split(":")
            if int(seed) in EVAL_SEEDS:
                raise SystemExit("orchard seed %s is an evaluation seed of tools/orchard_figures.py" % seed)
            cmd += ["--seed", seed, "--clusters", clusters]
        run(cmd)
    if not os.path.exists(os.path.join(d, "clouds", ".complete")):
        run([pomona, "extract-dataset", d])
        open(os.path.join(d, "clouds", ".complete"), "w").close()
    if not keep_images:
        drop_images(d)
    return d


def drop_images(d):
    """The orchard's stereo images and disparity files, once its clouds are extracted: training
    reads only the clouds and the labels, and a 60-cluster orchard's images are ~8 GB."""
    for name in os.listdir(d):
        cap = os.path.join(d, name)
        if not os.path.isdir(cap) or name == "clouds":
            continue
        for f in ("left.png", "right.png", "disparity.pfm", "gt_disparity.pfm"):
            if os.path.exists(os.path.join(cap, f)):
                os.remove(os.path.join(cap, f))


def mix(work, dirs):
    out = os.path.join(work, "mix")
    if not os.path.exists(os.path.join(out, "pairs.json")):
        run(["/usr/bin/python3", os.path.join(HERE, "merge_datasets.py"), "--out", out] + dirs)
        with open(os.path.join(out, "pairs.json")) as f:
            pairs = json.load(f)
        for p in pairs:
            if not p["a"].startswith("default__") and p["split"] == "test":
                p["split"] = "train"
        with open(os.path.join(out, "pairs.json.tmp"), "w") as f:
            json.dump(pairs, f, indent=1)
        os.replace(os.path.join(out, "pairs.json.tmp"), os.path.join(out, "pairs.json"))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--orchard", action="append", default=None, help="default, or SEED:CLUSTERS (repeatable)")
    ap.add_argument("--pomona", default=os.path.join(HERE, "..", "..", "build", "pomona"))
    ap.add_argument("--pretrain-minutes", type=float, default=0.0)
    ap.add_argument("--matcher-minutes", type=float, default=55.0)
    ap.add_argument("--gap-power", type=float, default=1.0)
    ap.add_argument("--growth", type=float, default=0.25)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--init", default=None, help="matcher checkpoint (.pt / .safetensors) training starts from")
    ap.add_argument("--lr", type=float, default=1e-4)
    ap.add_argument("--keep-images", action="store_true",
                    help="keep each orchard's stereo images and disparity files after extraction (~8 GB per 60 clusters)")
    a = ap.parse_args()
    work = os.path.abspath(a.work)
    os.makedirs(work, exist_ok=True)
    specs = a.orchard or ORCHARDS
    dirs = [orchard(a.pomona, work, s, a.keep_images) for s in specs]
    root = mix(work, dirs)
    pre = os.path.abspath(ENCODER)
    if a.pretrain_minutes > 0:
        pre = os.path.join(work, "pretrain.pt")
        if not os.path.exists(pre) or os.path.exists(pre + ".resume"):  # a kept state: trains on if --minutes grew
            P.pretrain(root, pre, minutes=a.pretrain_minutes, seed=a.seed, threads=a.threads)
    ck_path = os.path.join(work, "matcher.pt")
    cmd = "/usr/bin/python3 " + " ".join(sys.argv)
    if not os.path.exists(ck_path) or os.path.exists(ck_path + ".resume"):
        T.train(root, ck_path, pretrained=pre, minutes=a.matcher_minutes, seed=a.seed, threads=a.threads, lr=a.lr,
                gap_power=a.gap_power, aug=dict(data.MATCHER_AUG, growth=a.growth), command=cmd, init=a.init)
    ck = torch.load(ck_path)
    ck["data"] = ("pomona synth orchards %s (default: seed 1, 166 clusters, its train split trains and its val "
                  "split chooses the threshold; SEED:CLUSTERS: train and test clusters train, val clusters choose "
                  "the threshold), clouds by pomona extract-dataset, merged in %s" % (", ".join(specs), root))
    tmp = ck_path + ".export.tmp"
    torch.save(ck, tmp)
    out, g, card = X.export(tmp, a.out, pre if pre.endswith(".pt") else None, root, command=cmd, compact=True)
    os.remove(tmp)
    print("wrote", out, "and", g, "| threshold", card["threshold"], "| val F1", card["validation"]["f1"])


if __name__ == "__main__":
    main()
