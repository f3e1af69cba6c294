#!/usr/bin/python3
"""Accuracy over several synthetic orchards: mean (sd) per method, overall and by day gap.

    /usr/bin/python3 tools/orchard_figures.py [--pomona build/pomona] [--work /tmp/pomona-orchards]
        [--seeds 5501 5502 5503] [--clusters 60] [--methods transformer icp desc no-shape no-pos no-pretrain]
        [--split all] [--markdown OUT.md]

For each seed: `pomona synth --out WORK/s<seed> --clusters N --seed <seed>`, `pomona
extract-dataset`, then `pomona eval --split SPLIT --json` per method (the ablations through
--ablation). Seeds 5501-5503 are validation orchards (no training saw them, but the
fine-tuning chain was judged on them); the evaluation orchards' seeds are kept apart as
docs/evaluation.md says, and given here with --seeds once they are published. Every step is skipped when its output exists, so an interrupted run
resumes; results are WORK/s<seed>/eval_<method>.json. Prints a markdown table: per method the
mean and sample standard deviation over the orchards of the per-pair P / R / F1 (%) and of the
F1 at each day gap, and the per-orchard F1s."""
import argparse
import json
import os
import statistics
import subprocess
import sys

ABLATIONS = ("no-shape", "no-pos", "no-pretrain")
LABELS = {"transformer": "transformer (shipped model)", "icp": "ICP-Assoc", "desc": "Desc-Assoc", "feat": "Feat-Assoc",
          "no-shape": "ablation: no shape descriptor", "no-pos": "ablation: no positional descriptor",
          "no-pretrain": "ablation: no shape pre-training"}


def run(cmd, log):
    print("+ " + " ".join(cmd), file=sys.stderr, flush=True)
    with open(log, "a") as f:
        subprocess.run(cmd, check=True, stdout=f, stderr=f)


def orchard(pomona, work, seed, clusters):
    d = os.path.join(work, "s%d" % seed)
    log = os.path.join(work, "s%d.log" % seed)
    if not os.path.exists(os.path.join(d, "pairs.json")):
        run([pomona, "synth", "--out", d, "--clusters", str(clusters), "--seed", str(seed), "--force"], log)
    if not os.path.exists(os.path.join(d, "clouds", ".complete")):
        run([pomona, "extract-dataset", d], log)
        open(os.path.join(d, "clouds", ".complete"), "w").close()
    return d


def evaluate(pomona, d, method, split):
    out = os.path.join(d, "eval_%s_%s.json" % (method, split))
    if not os.path.exists(out):
        cmd = [pomona, "eval", d, "--split", split, "--json"]
        cmd += ["--method", "transformer", "--ablation", method] if method in ABLATIONS else ["--method", method]
        print("+ " + " ".join(cmd), file=sys.stderr, flush=True)
        r = subprocess.run(cmd, check=True, capture_output=True, text=True)
        tmp = out + ".tmp"
        with open(tmp, "w") as f:
            f.write(r.stdout[r.stdout.index("{"):])
        os.replace(tmp, out)
    with open(out) as f:
        return json.load(f)


def ms(values):
    m = 100 * statistics.mean(values)
    return "%.1f (%.1f)" % (m, 100 * statistics.stdev(values)) if len(values) > 1 else "%.1f" % m


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
    ap.add_argument("--pomona", default=os.path.join(root, "build", "pomona"))
    ap.add_argument("--work", default="/tmp/pomona-orchards")
    ap.add_argument("--seeds", type=int, nargs="+", default=[5501, 5502, 5503])
    ap.add_argument("--clusters", type=int, default=60)
    ap.add_argument("--methods", nargs="+", default=["transformer", "icp", "desc", "no-shape", "no-pos", "no-pretrain"])
    ap.add_argument("--split", default="all")
    ap.add_argument("--markdown", default=None)
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    res = {m: [] for m in a.methods}
    pairs = []
    for s in a.seeds:
        d = orchard(a.pomona, a.work, s, a.clusters)
        for m in a.methods:
            res[m].append(evaluate(a.pomona, d, m, a.split))
        pairs.append(res[a.methods[0]][-1]["overall"]["pairs"] if "overall" in res[a.methods[0]][-1] else None)
    gaps = sorted({int(g) for m in a.methods for r in res[m] for g in r["by_day_gap"]})
    head = "| method | P | R | F1 | " + " | ".join("%d d" % g for g in gaps) + " | F1 per orchard |"
    lines = ["Mean (sd) over %d fresh orchards (seeds %s, %d clusters each, split %s, pairs %s):" %
             (len(a.seeds), ", ".join(map(str, a.seeds)), a.clusters, a.split, " / ".join(map(str, pairs))), "",
             head, "|" + "---|" * (5 + len(gaps))]
    for m in a.methods:
        ov = [r["overall"] for r in res[m]]
        row = [LABELS.get(m, m), ms([o["precision"] for o in ov]), ms([o["recall"] for o in ov]),
               "**%s**" % ms([o["f1"] for o in ov]) if m == "transformer" else ms([o["f1"] for o in ov])]
        for g in gaps:
            v = [r["by_day_gap"][str(g)]["f1"] for r in res[m] if str(g) in r["by_day_gap"]]
            row.append(ms(v) if v else "-")
        row.append(" / ".join("%.1f" % (100 * o["f1"]) for o in ov))
        lines.append("| " + " | ".join(row) + " |")
    text = "\n".join(lines) + "\n"
    print(text)
    if a.markdown:
        with open(a.markdown + ".tmp", "w") as f:
            f.write(text)
        os.replace(a.markdown + ".tmp", a.markdown)


if __name__ == "__main__":
    main()
