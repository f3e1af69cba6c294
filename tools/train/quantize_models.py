"""Stores the large weight matrices of chosen model files as int8 with per-row scales, in place:

    /usr/bin/python3 tools/train/quantize_models.py --only NAME.safetensors [NAME ...]
        [--models models] [--min-numel 4096] [--data DATASET ...] [--dry-run]

For files whose figures are reported, not golden-tested (the ablation models): every float
tensor of two or more dims with at least --min-numel elements that the file holds itself (not a
shared shape encoder it names) becomes safetensors I8 plus an F32 `<name>.scale` per row
(tools/train/safetensors_io.py; runtime/weights.cpp reads it as q * scale). The network still
computes in fp32. The model card's `storage` record gets `i8_tensors` and `int8_parity`: the
int8 model's log assignment against the stored (fp16) model's on the golden pairs of a model with
the same positional mode (and on --data pairs: pairs.json + clouds/), with the share of
identical matches. A file that already holds I8 tensors is left as it is. Writes are atomic
(temp file + rename). Figures computed with these files must be measured again (README)."""
import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import safetensors_io as S  # noqa: E402
import shrink_models as SM  # noqa: E402


def quantizable(name, t, min_numel):
    return t.dim() >= 2 and t.numel() >= min_numel and not name.endswith(S.SCALE)


def match_share(ref, out):
    a = np.concatenate([np.asarray(ref["matches0"]).ravel(), np.asarray(ref["matches1"]).ravel()])
    b = np.concatenate([np.asarray(out["matches0"]).ravel(), np.asarray(out["matches1"]).ravel()])
    return float((a == b).mean()) if a.size else 1.0


def golden_pairs_for(models_dir, cfg):
    """Golden pairs of a model with the same pos_mode (the ablations have none of their own)."""
    for f in sorted(os.listdir(models_dir)):
        if not f.endswith(".golden.safetensors"):
            continue
        model = os.path.join(models_dir, f.replace(".golden.safetensors", ".safetensors"))
        if not os.path.exists(model):
            continue
        _, meta = S.load(model)
        card = json.loads(meta.get("model_card", "{}"))
        mcfg = dict(SM.M.DEFAULT_CONFIG)
        mcfg.update(card.get("config", {}))
        if mcfg["pos_mode"] == cfg["pos_mode"]:
            g, _ = S.load(os.path.join(models_dir, f))
            return SM.X.golden_pair_clouds({k: v.numpy() for k, v in g.items()}), f
    return SM.synthetic_pairs(cfg), "synthetic"


def quantize(models_dir, only, min_numel=4096, data_roots=(), dry_run=False, log=print):
    for n in only:
        path = os.path.join(models_dir, n)
        own, meta, dts = S.load(path, with_dtypes=True)
        if "I8" in dts.values():
            log("%s: already holds I8 tensors, left as it is" % n)
            continue
        full, _ = S.load_model(path)
        card = json.loads(meta["model_card"])
        cfg = dict(SM.M.DEFAULT_CONFIG)
        cfg.update(card["config"])
        th = card["threshold"]
        i8 = sorted(k for k, t in own.items() if quantizable(k, t, min_numel))
        q = dict(full)
        for k in i8:
            qa, s = S.quantize_rows(own[k].numpy())
            q[k] = SM.torch.from_numpy(S.dequantize_rows(qa, s))
        pc, src = golden_pairs_for(models_dir, cfg)
        ref = SM.outputs(SM.net_of(full, cfg), pc, cfg, th)
        out = SM.outputs(SM.net_of(q, cfg), pc, cfg, th)
        par = [{"pairs": len(pc), "pairs_of": src, "log_assignment_rel_error": SM.rel(out["log_assignment"],
                                                                                     ref["log_assignment"]),
                "matches_identical_share": match_share(ref, out)}]
        for root in data_roots:
            dp = SM.dataset_pairs(root, cfg)
            r2 = SM.outputs(SM.net_of(full, cfg), dp, cfg, th)
            o2 = SM.outputs(SM.net_of(q, cfg), dp, cfg, th)
            par.append({"pairs": len(dp), "pairs_of": os.path.abspath(root),
                        "log_assignment_rel_error": SM.rel(o2["log_assignment"], r2["log_assignment"]),
                        "matches_identical_share": match_share(r2, o2)})
        for p in par:
            log("%s: int8 vs stored on %d pairs of %s: log assignment rel err %.3g, identical matches %.4f"
                % (n, p["pairs"], p["pairs_of"], p["log_assignment_rel_error"], p["matches_identical_share"]))
        storage = dict(card.get("storage") or {})
        storage["dtype"] = "mixed"
        storage["i8_tensors"] = i8
        storage["int8_parity"] = par
        storage["note"] = ("large matrices stored int8 with one F32 scale per row (safetensors I8 + <name>.scale, "
                           "tools/train/quantize_models.py), the rest as before; computed in fp32. "
                           + storage.get("note", ""))
        card["storage"] = storage
        meta = dict(meta)
        meta["model_card"] = json.dumps(card, sort_keys=True)
        dtypes = {k: ("I8" if k in i8 else dts[k]) for k in own}
        before = os.path.getsize(path)
        if not dry_run:
            tmp = path + ".tmp"
            S.save(tmp, own, meta, dtypes)
            os.replace(tmp, path)
        log("%s %s: %d tensors int8, %.2f -> %.2f MB" % ("would write" if dry_run else "wrote", n, len(i8),
                                                       before / 1e6, os.path.getsize(path) / 1e6))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--models", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "models"))
    ap.add_argument("--only", nargs="+", required=True, help="model file names to quantize")
    ap.add_argument("--min-numel", type=int, default=4096)
    ap.add_argument("--data", nargs="*", default=(), help="datasets whose pairs are added to the parity report")
    ap.add_argument("--dry-run", action="store_true")
    ap.add_argument("--threads", type=int, default=None)
    a = ap.parse_args()
    import runtime_setup
    runtime_setup.setup(a.threads)
    quantize(os.path.normpath(a.models), a.only, a.min_numel, a.data, a.dry_run)


if __name__ == "__main__":
    main()
