"""Shrinks the model files of a folder (models/ by default) in place, reproducibly:

    /usr/bin/python3 tools/train/shrink_models.py [--models models] [--only NAME.safetensors ...]
        [--fp32] [--keep-decoder] [--keep-all-heads] [--data DATASET ...] [--dry-run]

1. fp16: every float tensor is stored as safetensors F16 (IEEE round to nearest even) when the
   model passes the parity rule on its golden pairs: the fp16-rounded model's log assignment
   within 1e-3 relative (||a - b|| / ||b||) of the fp32 model's and its matches identical.
   A model that fails keeps its encoder fp32, and if that still fails, every tensor fp32.
   Tensors outside the F16 range stay F32.
2. One shared shape encoder: models whose `shape_encoder.*` tensors are identical (after the
   fp16 rounding) and that all pass with it in fp16 get them from one file,
   pomona_shape_encoder.safetensors (more groups: pomona_shape_encoder_<crc>.safetensors),
   named in the model's `__metadata__.shape_encoder_file` (relative to the model's folder)
   with `shape_encoder_crc32`, the CRC-32 of that file's tensor data. A model whose encoder
   is its own (no-pretrain) keeps it in its file.
3. Tensors inference never reads are dropped: the pre-training decoder (`shape_decoder.*`,
   --keep-decoder keeps it) and the assignment heads of every layer but the last
   (`match_assignment.l`, l < n_layers - 1; --keep-all-heads keeps them).
4. Each <model>.golden.safetensors is written again from its own inputs (points) with PyTorch
   and the stored (rounded) weights, in the slim form (export.golden_tensors), so the runtime's
   golden test stays at its 1e-4 tolerance.

Each model card gets a `storage` record (dtypes, the shared encoder file, what was dropped,
the parity figures against fp32). The golden pairs decide; --data adds pairs of datasets
(pairs.json + clouds/, e.g. from pomona synth + extract-dataset) to the report only.
Running it again on its own output rewrites identical files (the rounding is idempotent and
the parity record of the first run is kept)."""
import argparse
import hashlib
import json
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import evaluate as E  # noqa: E402
import export as X  # noqa: E402
import model as M  # noqa: E402
import safetensors_io as S  # noqa: E402

SHARED = "pomona_shape_encoder.safetensors"
ENCODER_FORMAT = "pomona-shape-encoder-1"
TOL = 1e-3
F16_MAX = 65504.0


def is_encoder_file(meta):
    return meta.get("format") == ENCODER_FORMAT


def rounded(t):
    """t rounded to fp16 (as float32), or None when a finite value lies outside the F16 range."""
    fin = t[torch.isfinite(t)]
    if fin.numel() and fin.abs().max().item() > F16_MAX:
        return None
    return t.to(torch.float16).to(torch.float32)


def rel(a, b):
    a, b = np.asarray(a, np.float64).ravel(), np.asarray(b, np.float64).ravel()
    nb = np.linalg.norm(b)
    return float(np.linalg.norm(a - b) / (nb if nb > 0 else 1.0))


def net_of(tensors, cfg):
    return E.net_from_tensors(tensors, cfg)


def outputs(net, pair_clouds, cfg, threshold):
    return X.golden_tensors(net, None, pair_clouds, cfg, threshold)


def parity(ref, out):
    """Relative errors of out against ref (golden_tensors dicts) and whether matches agree."""
    r = {"log_assignment_rel_error": rel(out["log_assignment"], ref["log_assignment"]),
         "matches_identical": bool(np.array_equal(out["matches0"], ref["matches0"]) and
                                   np.array_equal(out["matches1"], ref["matches1"])),
         "matches": int((ref["matches0"] >= 0).sum())}
    if "shape_descriptors" in ref:
        r["shape_descriptor_rel_error"] = rel(out["shape_descriptors"], ref["shape_descriptors"])
    return r


def passes(p):
    return p["matches_identical"] and p["log_assignment_rel_error"] <= TOL and \
        p.get("shape_descriptor_rel_error", 0.0) <= TOL


def dataset_pairs(root, cfg, limit=200):
    """Pair clouds of a dataset (test split first), as golden_tensors takes them."""
    import data
    caps, pairs = data.load_dataset(root)
    pairs = sorted(pairs, key=lambda p: (p.get("split") != "test", p["a"], p["b"]))[:limit]
    pb = data.PairBatcher(caps, pairs, cfg["max_tokens"], cfg["pos_mode"])
    return [pb.sample(None, p, train=False)["clouds"] for p in pairs]


def synthetic_pairs(cfg, n=8, seed=0):
    """Ellipsoid-cap pairs (tests/pipeline/matcher_golden.py) when the folder has no golden pairs."""
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tests", "pipeline"))
    import matcher_golden
    return matcher_golden.synthetic_pairs(n, cfg["max_tokens"], np.random.default_rng(seed))


def enc_key(tensors):
    h = hashlib.sha256()
    for k in sorted(t for t in tensors if t.startswith("shape_encoder.")):
        r = rounded(tensors[k])
        h.update(k.encode())
        h.update((r if r is not None else tensors[k]).numpy().astype("<f4").tobytes())
    return h.hexdigest()


def shrink(models_dir, only=None, fp32=False, keep_decoder=False, keep_all_heads=False, data_roots=(),
           dry_run=False, log=print):
    wrote = "would write" if dry_run else "wrote"
    names = sorted(f for f in os.listdir(models_dir)
                   if f.endswith(".safetensors") and not f.endswith(".golden.safetensors"))
    models, enc_files = {}, {}
    for n in names:
        path = os.path.join(models_dir, n)
        t, meta, dts = S.load_model(path, with_dtypes=True)
        if is_encoder_file(meta):
            enc_files[n] = (t, meta)
            continue
        if "model_card" not in meta:
            log("skip %s: no model card" % n)
            continue
        card = json.loads(meta["model_card"])
        cfg = dict(M.DEFAULT_CONFIG)
        cfg.update(card["config"])
        models[n] = {"path": path, "tensors": t, "meta": meta, "dtypes": dts, "card": card, "cfg": cfg}
    # a model holding I8 tensors (tools/train/quantize_models.py) is left as it is
    for n in sorted(n for n in models if "I8" in models[n]["dtypes"].values() and (only is None or n in only)):
        log("skip %s: holds I8 tensors (quantize_models.py)" % n)
    todo = [n for n in models if (only is None or n in only) and "I8" not in models[n]["dtypes"].values()]
    goldens = {n: os.path.join(models_dir, n[:-len(".safetensors")] + ".golden.safetensors") for n in models}
    golden_in = {}
    for n in models:
        if os.path.exists(goldens[n]):
            g, gmeta = S.load(goldens[n])
            golden_in[n] = (X.golden_pair_clouds({k: v.numpy() for k, v in g.items()}), gmeta, g)

    def pairs_for(n):
        """Golden pairs of the model, else those of a model with the same pos_mode."""
        if n in golden_in:
            return golden_in[n][0], n
        for o in sorted(golden_in):
            if models[o]["cfg"]["pos_mode"] == models[n]["cfg"]["pos_mode"]:
                return golden_in[o][0], o
        return synthetic_pairs(models[n]["cfg"]), "synthetic"

    # Encoder groups (identical after rounding); an existing shared file joins its group.
    groups = {}
    for n in models:
        if models[n]["cfg"]["use_shape"]:
            groups.setdefault(enc_key(models[n]["tensors"]), []).append(n)
    enc_key_of_file = {f: enc_key(t) for f, (t, _) in enc_files.items()}

    plan = {}
    for n in todo:
        m = models[n]
        cfg, th = m["cfg"], m["card"]["threshold"]
        keep = {k: v for k, v in m["tensors"].items()
                if (keep_decoder or not k.startswith("shape_decoder.")) and
                (keep_all_heads or not k.startswith("match_assignment.") or
                 k.startswith("match_assignment.%d." % (cfg["n_layers"] - 1)))}
        dropped = sorted({(".".join(k.split(".")[:2]) if k.startswith("match_assignment.") else k.split(".")[0]) + ".*"
                          for k in m["tensors"] if k not in keep})
        pc, pair_src = pairs_for(n)
        ref = outputs(net_of(m["tensors"], cfg), pc, cfg, th)
        if n in golden_in:
            gold = golden_in[n][2]
            log("%s: fp32 model vs its stored golden: log assignment rel err %.2g, matches identical %s"
                % (n, rel(ref["log_assignment"], gold["log_assignment"].numpy()),
                   np.array_equal(ref["matches0"], gold["matches0"].numpy())))
        f16_ok = {k: rounded(v) is not None for k, v in keep.items()}
        tries = [] if fp32 else ["all", "encoder-f32"] if cfg["use_shape"] else ["all"]
        choice, chosen, p = "none", None, None
        for tr in tries:
            cand = {k: (rounded(v) if f16_ok[k] and not (tr == "encoder-f32" and k.startswith("shape_encoder."))
                        else v) for k, v in keep.items()}
            p = parity(ref, outputs(net_of(cand, cfg), pc, cfg, th))
            log("%s: fp16 (%s) on %d pairs of %s: log assignment rel err %.3g, shape descriptors rel err %s, "
                "matches identical %s" % (n, tr, len(pc), pair_src, p["log_assignment_rel_error"],
                                         "%.3g" % p["shape_descriptor_rel_error"] if "shape_descriptor_rel_error" in p
                                         else "-", p["matches_identical"]))
            if passes(p):
                choice, chosen = tr, cand
                break
        if chosen is None:
            chosen = dict(keep)
        dtypes = {k: ("F16" if choice != "none" and f16_ok[k] and
                      not (choice == "encoder-f32" and k.startswith("shape_encoder.")) else "F32") for k in keep}
        extra = []
        for root in data_roots:
            dp = dataset_pairs(root, cfg)
            e = parity(outputs(net_of(m["tensors"], cfg), dp, cfg, th), outputs(net_of(chosen, cfg), dp, cfg, th))
            e["data"] = os.path.abspath(root)
            e["pairs"] = len(dp)
            extra.append(e)
            log("%s: on %d pairs of %s: log assignment rel err %.3g, matches identical %s"
                % (n, len(dp), root, e["log_assignment_rel_error"], e["matches_identical"]))
        plan[n] = {"tensors": chosen, "dtypes": dtypes, "choice": choice, "parity": p, "pairs": (len(pc), pair_src),
                   "dropped": dropped, "extra": extra}

    # Shared encoders: a group with an existing shared file, or of >= 2 models being rewritten,
    # whose encoder passed in fp16 (choice "all"), takes its encoder from one file.
    shared_of, enc_out = {}, {}
    for key, users in sorted(groups.items(), key=lambda kv: (-len(kv[1]), kv[0])):
        cands = [u for u in users if u in plan and plan[u]["choice"] == "all"]
        existing = sorted(f for f, k in enc_key_of_file.items() if k == key)
        if not existing and len(cands) < 2:
            continue
        taken = set(enc_files) | set(enc_out.values())
        fname = existing[0] if existing else SHARED if SHARED not in taken else \
            "pomona_shape_encoder_%s.safetensors" % key[:8]
        for u in cands:
            shared_of[u] = fname
        enc_out[key] = fname
    for key, fname in enc_out.items():
        users = sorted(set(u for u, f in shared_of.items() if f == fname) |
                       set(u for u in models if u not in plan and models[u]["meta"].get("shape_encoder_file") == fname))
        if not users:
            log("note: %s is named by no model" % fname)
            continue
        src = models[users[0]]
        et = {k: rounded(v) for k, v in src["tensors"].items() if k.startswith("shape_encoder.")}
        cfg = src["cfg"]
        card = {"format": ENCODER_FORMAT,
                "config": {"encoder_channels": cfg["encoder_channels"], "shape_dim": cfg["shape_dim"],
                           "voxel_size": cfg["voxel_size"]},
                "what": "the frozen pre-trained shape encoder (tools/train/pretrain.py) of the models that name "
                        "this file in their shape_encoder_file metadata",
                "used_by": users, "dtype": "F16", "written_by": "tools/train/shrink_models.py"}
        path = os.path.join(models_dir, fname)
        if not dry_run:
            S.save(path, et, {"format": ENCODER_FORMAT, "card": json.dumps(card, sort_keys=True)},
                   {k: "F16" for k in et})
        log(wrote + " %s (%d tensors, %.2f MB), used by %s" % (fname, len(et), os.path.getsize(path) / 1e6 if
                                                             os.path.exists(path) else 0, ", ".join(users)))

    for n, pl in plan.items():
        m = models[n]
        card = dict(m["card"])
        tensors, dtypes = dict(pl["tensors"]), dict(pl["dtypes"])
        meta = {k: v for k, v in m["meta"].items() if k not in ("shape_encoder_file", "shape_encoder_crc32")}
        enc = shared_of.get(n)
        if enc:
            for k in [k for k in tensors if k.startswith("shape_encoder.")]:
                del tensors[k], dtypes[k]
            meta["shape_encoder_file"] = enc
            meta["shape_encoder_crc32"] = S.data_crc32(os.path.join(models_dir, enc)) if not dry_run else "?"
        kinds = sorted(set(dtypes.values()))
        storage = {"dtype": kinds[0] if len(kinds) == 1 else "mixed",
                   "f32_tensors": sorted(k for k, v in dtypes.items() if v == "F32"),
                   "shape_encoder_file": enc,
                   "dropped": pl["dropped"],
                   "written_by": "tools/train/shrink_models.py",
                   "parity_vs_f32": dict(pl["parity"] or {}, pairs=pl["pairs"][0],
                                         pairs_of=(pl["pairs"][1][:-len(".safetensors")] + ".golden.safetensors"
                                                   if pl["pairs"][1].endswith(".safetensors") else pl["pairs"][1]),
                                         tolerance=TOL)}
        if pl["extra"]:
            storage["parity_vs_f32_datasets"] = pl["extra"]
        if pl["choice"] == "none":
            storage["parity_vs_f32"] = None
        old = card.get("storage")
        if old and old.get("parity_vs_f32") and "F16" in m["dtypes"].values():
            storage["parity_vs_f32"] = old["parity_vs_f32"]      # first run's record (input was fp32 then)
            storage["dropped"] = sorted(set(storage["dropped"]) | set(old.get("dropped", [])))
            if old.get("parity_vs_f32_datasets") and not pl["extra"]:
                storage["parity_vs_f32_datasets"] = old["parity_vs_f32_datasets"]
        storage["note"] = ("weights stored %s (widened exactly to fp32 on load)%s" %
                           ("fp16 (safetensors F16)" if storage["dtype"] == "F16" else storage["dtype"],
                            "; shape_encoder.* come from the shared file %s beside this one" % enc if enc else ""))
        card["storage"] = storage
        card["decoder_included"] = any(k.startswith("shape_decoder.") for k in tensors)
        meta["model_card"] = json.dumps(card, sort_keys=True)
        if not dry_run:
            S.save(m["path"], tensors, meta, dtypes)
        log(wrote + " %s: %s, %d tensors, %.2f MB%s" % (n, storage["dtype"], len(tensors),
                                                      os.path.getsize(m["path"]) / 1e6,
                                                      ", encoder from " + enc if enc else ""))
        if n in golden_in:
            pc, gmeta, _ = golden_in[n]
            g = outputs(net_of(pl["tensors"], m["cfg"]), pc, m["cfg"], m["card"]["threshold"])
            gmeta = dict(gmeta)
            gmeta["weights"] = "outputs of the stored weights (%s), tools/train/shrink_models.py" % storage["dtype"]
            if not dry_run:
                S.save(goldens[n], g, gmeta)
            log(wrote + " %s (%.2f MB)" % (os.path.basename(goldens[n]), os.path.getsize(goldens[n]) / 1e6))
    return plan


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--models", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "models"))
    ap.add_argument("--only", nargs="*", default=None, help="model file names to rewrite (default: all)")
    ap.add_argument("--fp32", action="store_true", help="no fp16: only drop the unused tensors (a shared encoder file is fp16)")
    ap.add_argument("--keep-decoder", action="store_true")
    ap.add_argument("--keep-all-heads", action="store_true")
    ap.add_argument("--data", nargs="*", default=(), help="datasets whose pairs are added to the report")
    ap.add_argument("--dry-run", action="store_true")
    ap.add_argument("--threads", type=int, default=None)
    a = ap.parse_args()
    import runtime_setup
    runtime_setup.setup(a.threads)
    plan = shrink(os.path.normpath(a.models), a.only, a.fp32, a.keep_decoder, a.keep_all_heads, a.data, a.dry_run)
    bad = [n for n, p in plan.items() if p["choice"] != "all"]
    if bad:
        print("kept (partly) fp32 for parity:", ", ".join(bad))


if __name__ == "__main__":
    main()
