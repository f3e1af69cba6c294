"""Dataset I/O (PLY clouds from `pomona extract`, labels.json, pairs.json) and augmentation.

On-disk layout read here:
    <dataset>/pairs.json                 [{"a": capture, "b": capture, "day_gap": int, "split": str}]
                                         (a top-level {"pairs": [...]} wrapper is accepted too)
    <dataset>/clouds/<capture>.ply       one PLY per capture, every fruitlet cloud of that image
    <dataset>/<capture>/labels.json      {"masks": {"<mask id>": {"fruitlet_id": int}, ...}, ...}

PLY (binary_little_endian 1.0): element vertex with float x, y, z (metres, already centred per
image) and int instance (= mask id); other vertex properties are skipped. Header comments
`comment pomona offset X Y Z`, `comment pomona tag_id N|none`,
`comment pomona detections ID,ID,...` (every mask id, also those without a cloud).

labels.json fields relied on: only `masks[<id>].fruitlet_id` (ids may be keys as strings or
ints; `masks` may also be a list of objects carrying `mask_id` or `id`). A fruitlet_id that is
missing, null or negative means "no identity": that fruitlet matches nothing. Everything else
in the file is ignored.
"""
import json
import math
import os

import numpy as np

_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}


def read_ply(path):
    """-> dict(points float32 [n,3], instance int64 [n], offset [3] or None, tag_id int|None,
    detections list[int] or None)."""
    with open(path, "rb") as f:
        raw = f.read()
    end = raw.find(b"end_header")
    if end < 0:
        raise ValueError("%s: no end_header" % path)
    nl = raw.find(b"\n", end)
    header = raw[:end].decode("ascii", "replace").splitlines()
    body = raw[nl + 1:]
    fmt = None
    elements = []          # (name, count, [(prop, dtype)])
    offset, tag_id, detections = None, None, None
    for line in header:
        t = line.strip().split()
        if not t:
            continue
        if t[0] == "format":
            fmt = t[1]
        elif t[0] == "comment" and len(t) >= 3 and t[1] == "pomona":
            if t[2] == "offset" and len(t) >= 6:
                offset = [float(v) for v in t[3:6]]
            elif t[2] == "tag_id" and len(t) >= 4:
                tag_id = None if t[3] == "none" else int(t[3])
            elif t[2] == "detections":
                s = "".join(t[3:])
                detections = [int(v) for v in s.split(",") if v != ""]
        elif t[0] == "element":
            elements.append((t[1], int(t[2]), []))
        elif t[0] == "property":
            if t[1] == "list":
                raise ValueError("%s: list properties are not supported" % path)
            elements[-1][2].append((t[2], _PLY_TYPES[t[1]]))
    if fmt != "binary_little_endian":
        raise ValueError("%s: format %r, expected binary_little_endian" % (path, fmt))
    pos = 0
    verts = None
    for name, count, props in elements:
        dt = np.dtype([(p, "<" + d) for p, d in props])
        arr = np.frombuffer(body, dtype=dt, count=count, offset=pos)
        pos += dt.itemsize * count
        if name == "vertex":
            verts = arr
    if verts is None or len(verts) == 0:
        pts = np.zeros((0, 3), np.float32)
        inst = np.zeros((0,), np.int64)
    else:
        pts = np.stack([verts["x"], verts["y"], verts["z"]], 1).astype(np.float32)
        inst = verts["instance"].astype(np.int64)
    return {"points": pts, "instance": inst, "offset": offset, "tag_id": tag_id, "detections": detections}


def write_ply(path, points, instance, offset=(0.0, 0.0, 0.0), tag_id=None, detections=None):
    """Writes the format `pomona extract` writes (used by the tests' synthetic datasets)."""
    points = np.asarray(points, np.float32).reshape(-1, 3)
    instance = np.asarray(instance, np.int32).reshape(-1)
    if detections is None:
        detections = sorted(set(int(i) for i in instance))
    hdr = ["ply", "format binary_little_endian 1.0",
           "comment pomona offset %.9g %.9g %.9g" % tuple(offset),
           "comment pomona tag_id %s" % ("none" if tag_id is None else int(tag_id)),
           "comment pomona detections " + ",".join(str(int(d)) for d in detections),
           "element vertex %d" % len(points),
           "property float x", "property float y", "property float z", "property int instance",
           "end_header"]
    rec = np.zeros(len(points), dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("instance", "<i4")])
    rec["x"], rec["y"], rec["z"], rec["instance"] = points[:, 0], points[:, 1], points[:, 2], instance
    with open(path, "wb") as f:
        f.write(("\n".join(hdr) + "\n").encode("ascii"))
        f.write(rec.tobytes())


def read_labels(path):
    """-> {mask_id: fruitlet_id or None}. Tolerant of missing file (returns {})."""
    if not os.path.exists(path):
        return {}
    with open(path) as f:
        js = json.load(f)
    # pomona's labels.json (pipeline/capture/labels.cpp) lists {"id", "fruitlet_id"} under
    # "detections"; the older "masks" mapping is accepted too.
    masks = (js.get("detections", js.get("masks", {})) if isinstance(js, dict) else js)
    items = []
    if isinstance(masks, dict):
        items = list(masks.items())
    elif isinstance(masks, list):
        for m in masks:
            if isinstance(m, dict):
                mid = m.get("mask_id", m.get("id"))
                if mid is not None:
                    items.append((mid, m))
    out = {}
    for k, v in items:
        try:
            mid = int(k)
        except (TypeError, ValueError):
            continue
        fid = v.get("fruitlet_id") if isinstance(v, dict) else v
        try:
            fid = int(fid) if fid is not None else None
        except (TypeError, ValueError):
            fid = None
        if fid is not None and fid < 0:
            fid = None
        out[mid] = fid
    return out


def read_pairs(path):
    with open(path) as f:
        js = json.load(f)
    if isinstance(js, dict):
        js = js.get("pairs", [])
    pairs = []
    for p in js:
        pairs.append({"a": str(p["a"]), "b": str(p["b"]),
                      "day_gap": int(p.get("day_gap", 0) or 0),
                      "split": str(p.get("split", "train"))})
    return pairs


class Fruitlet:
    __slots__ = ("mask_id", "points", "fruitlet_id")

    def __init__(self, mask_id, points, fruitlet_id):
        self.mask_id, self.points, self.fruitlet_id = mask_id, points, fruitlet_id


class Capture:
    """One image: its fruitlets with a cloud (sorted by mask id) and every detection id."""

    def __init__(self, name, fruitlets, detections, labels):
        self.name, self.fruitlets, self.detections, self.labels = name, fruitlets, detections, labels


def load_capture(root, name, min_points=1):
    """Extracted clouds (root/clouds/NAME.ply) or, for a scan capture, NAME/clouds.ply."""
    path = os.path.join(root, "clouds", name + ".ply")
    if not os.path.exists(path) and os.path.exists(os.path.join(root, name, "clouds.ply")):
        path = os.path.join(root, name, "clouds.ply")
    ply = read_ply(path)
    labels = read_labels(os.path.join(root, name, "labels.json"))
    fr = []
    inst = ply["instance"]
    for mid in np.unique(inst):
        pts = ply["points"][inst == mid]
        if len(pts) >= max(min_points, 4):
            fr.append(Fruitlet(int(mid), np.ascontiguousarray(pts), labels.get(int(mid))))
    det = ply["detections"] if ply["detections"] is not None else [f.mask_id for f in fr]
    return Capture(name, fr, det, labels)


def load_dataset(root, splits=None):
    """-> (captures {name: Capture}, pairs [dict]) for the pairs of the given splits."""
    pairs = read_pairs(os.path.join(root, "pairs.json"))
    if splits is not None:
        pairs = [p for p in pairs if p["split"] in splits]
    caps = {}
    for p in pairs:
        for n in (p["a"], p["b"]):
            if n not in caps:
                caps[n] = load_capture(root, n)
    pairs = [p for p in pairs if caps[p["a"]].fruitlets and caps[p["b"]].fruitlets]
    return caps, pairs


def select_tokens(fruitlets, max_tokens):
    """Inference rule when an image has more than max_tokens clouds: keep the max_tokens with the
    most points (ties: lower mask id), then order them by mask id."""
    if len(fruitlets) <= max_tokens:
        return list(fruitlets)
    order = sorted(fruitlets, key=lambda f: (-len(f.points), f.mask_id))[:max_tokens]
    return sorted(order, key=lambda f: f.mask_id)


def gt_matches(ids_a, ids_b):
    """Ground truth from fruitlet ids (None matches nothing) -> m0 [na], m1 [nb] (-1 unmatched)."""
    m0 = np.full(len(ids_a), -1, np.int64)
    m1 = np.full(len(ids_b), -1, np.int64)
    where = {}
    for j, f in enumerate(ids_b):
        if f is not None and f not in where:
            where[f] = j
    for i, f in enumerate(ids_a):
        if f is not None and f in where and m1[where[f]] < 0:
            m0[i] = where[f]
            m1[where[f]] = i
    return m0, m1


# ----------------------------------------------------------------------------------------------
# Augmentation
# ----------------------------------------------------------------------------------------------

def random_rotation(rng, max_deg):
    """Rotation about a uniformly random axis by an angle uniform in [-max_deg, max_deg]."""
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis) + 1e-12
    a = math.radians(rng.uniform(-max_deg, max_deg))
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(a) * K + (1 - math.cos(a)) * (K @ K)


def z_rotation(a):
    """Rotation by angle a (radians) about the z axis."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def uniform_rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


MATCHER_AUG = {
    "cluster_scale": 0.10, "cluster_rot_deg": 10.0,
    "fruit_rot_deg": 10.0, "fruit_scale": 0.10,
    "jitter_m": 0.0003,          # Gaussian sigma per point, metres
    "shift_m": 0.0015,           # Gaussian sigma per fruitlet and axis, metres
    "keep_min": 0.6,             # each fruitlet keeps a uniform fraction in [keep_min, 1] of points
    "min_points": 30,
    "drop_fruitlet_p": 0.4, "flip_p": 0.5, "swap_p": 0.5,
    "z_rot_deg": 0.0,            # extra whole-image rotation about z (the laser scans' test rotation)
    "growth": 0.0,               # one image's fruitlets all grown by U(1, 1 + growth) about their centroids
    "pair_log_scale": 0.0,       # both images scaled by exp(U(-s, s)) about the origin (plants of other sizes)
    "merge_p": 0.0,              # per image: two neighbouring clouds become one (the larger's identity)
    "split_p": 0.0,              # per image: one cloud becomes two halves (one keeps the identity)
}


def merge_split_clouds(caps, names, min_points=30):
    """The extra clouds the merge / split augmentation uses, {(capture, key): points}: each
    cloud merged with its nearest neighbour (key ("merge", mask, other)) and each cloud of at
    least 2 * min_points points cut in two across its longest axis (keys ("split", mask, 0|1)),
    as organs (or fruitlets in touching masks) merge and split from one day to the next."""
    out = {}
    for n in names:
        fr = caps[n].fruitlets
        cen = np.array([f.points.mean(0) for f in fr]) if fr else np.zeros((0, 3))
        for i, f in enumerate(fr):
            if len(fr) > 1:
                d = np.linalg.norm(cen - cen[i], axis=1)
                d[i] = np.inf
                j = int(np.argmin(d))
                out[(n, ("merge", f.mask_id, fr[j].mask_id))] = np.concatenate([f.points, fr[j].points])
            if len(f.points) >= 2 * min_points:
                x = f.points - cen[i]
                axis = np.linalg.svd(x, full_matrices=False)[2][0]
                side = x @ axis >= 0
                if min(side.sum(), (~side).sum()) >= min_points:
                    out[(n, ("split", f.mask_id, 0))] = f.points[side]
                    out[(n, ("split", f.mask_id, 1))] = f.points[~side]
    return out


def merge_split(rng, name, fruitlets, extra, merge_of, aug):
    """One image's clouds with, at aug's rates, a cloud merged with its nearest neighbour (the
    merged cloud keeps the larger's identity) or cut in two (the larger half keeps it).
    merge_of: {(capture, mask): its key in extra for the merge}."""
    fr = list(fruitlets)
    if len(fr) > 2 and rng.random() < aug.get("merge_p", 0.0):
        i = int(rng.integers(len(fr)))
        key = merge_of.get((name, fr[i].mask_id))
        j = next((t for t, f in enumerate(fr) if key and f.mask_id == key[1][2]), None)
        if j is not None:
            big = fr[i] if len(fr[i].points) >= len(fr[j].points) else fr[j]
            merged = Fruitlet(key[1], extra[key], big.fruitlet_id)
            fr = [f for t, f in enumerate(fr) if t not in (i, j)] + [merged]
    if rng.random() < aug.get("split_p", 0.0) and fr:
        i = int(rng.integers(len(fr)))
        halves = [(name, ("split", fr[i].mask_id, h)) for h in (0, 1)]
        if isinstance(fr[i].mask_id, int) and halves[0] in extra:
            a, b = extra[halves[0]], extra[halves[1]]
            keep = 0 if len(a) >= len(b) else 1
            parts = [Fruitlet(halves[h][1], extra[halves[h]], fr[i].fruitlet_id if h == keep else None) for h in (0, 1)]
            fr = fr[:i] + fr[i + 1:] + parts
    return fr


def augment_image(rng, clouds, flip, aug=MATCHER_AUG, grow=1.0, scale=1.0):
    """Matcher augmentation of one image's fruitlet clouds (metres, per-image centred frame).
    Cluster: scale +-10 %, rotation <= 10 deg about the image origin; each fruitlet: rotation
    <= 10 deg and scale +-10 % about its centroid, Gaussian shift, point drop, Gaussian jitter;
    flip negates x (decided per pair so both images flip together); grow scales every fruitlet
    about its centroid (the growth between two capture days, drawn per pair); scale scales the
    whole image about its origin (drawn per pair, so both images of a pair share it)."""
    R = random_rotation(rng, aug["cluster_rot_deg"])
    if aug.get("z_rot_deg", 0.0) > 0:
        R = z_rotation(math.radians(rng.uniform(-aug["z_rot_deg"], aug["z_rot_deg"]))) @ R
    sc = (1.0 + rng.uniform(-aug["cluster_scale"], aug["cluster_scale"])) * scale
    out = []
    for p in clouds:
        p = np.asarray(p, np.float64)
        n = len(p)
        keep = max(min(n, aug["min_points"]), int(round(n * rng.uniform(aug["keep_min"], 1.0))))
        if keep < n:
            p = p[rng.choice(n, keep, replace=False)]
        c = p.mean(0)
        Rf = random_rotation(rng, aug["fruit_rot_deg"])
        sf = 1.0 + rng.uniform(-aug["fruit_scale"], aug["fruit_scale"])
        q = (p - c) @ Rf.T * (sf * grow) + c + rng.normal(scale=aug["shift_m"], size=3)
        q = q + rng.normal(scale=aug["jitter_m"], size=q.shape)
        q = (q @ R.T) * sc
        if flip:
            q[:, 0] = -q[:, 0]
        out.append(q)
    return out


def augment_shape(rng, points):
    """Shape pre-training augmentation of one fruitlet cloud, in units of its own size:
    random rotation (uniform SO(3)), random axis flips, leaf-like occlusion (points inside a
    random sphere near the surface removed, p=0.5), elastic deformation (sum of 3 random
    Gaussian bumps), Gaussian jitter, random point drop."""
    p = np.asarray(points, np.float64)
    c = p.mean(0)
    x = p - c
    r = float(np.max(np.linalg.norm(x, axis=1))) or 1.0
    x = x / r
    x = x @ uniform_rotation(rng).T
    x = x * np.where(rng.random(3) < 0.5, -1.0, 1.0)
    if rng.random() < 0.5 and len(x) > 60:
        ctr = x[rng.integers(len(x))] * rng.uniform(1.0, 1.4)
        rad = rng.uniform(0.3, 0.6)
        m = np.linalg.norm(x - ctr, axis=1) > rad
        if m.sum() >= 40:
            x = x[m]
    for _ in range(3):
        ctr = rng.normal(size=3) * 0.5
        amp = rng.normal(size=3) * 0.05
        w = np.exp(-np.sum((x - ctr) ** 2, 1) / (2 * 0.4 ** 2))
        x = x + w[:, None] * amp
    x = x + rng.normal(scale=0.01, size=x.shape)
    n = len(x)
    keep = max(min(n, 40), int(round(n * rng.uniform(0.6, 1.0))))
    if keep < n:
        x = x[rng.choice(n, keep, replace=False)]
    return x * r + c


class PairBatcher:
    """Turns pairs into padded matcher inputs; training applies MATCHER_AUG and uses, for the
    shape part, one of the cached augmented descriptors of each fruitlet."""

    def __init__(self, caps, pairs, max_tokens, pos_mode, aug=MATCHER_AUG, extra=None, pos_norm="none"):
        """extra: merge_split_clouds() of the training captures (when aug merges or splits);
        pos_norm: the model's (model.image_corners)."""
        self.caps, self.pairs, self.T, self.pos_mode, self.aug = caps, pairs, max_tokens, pos_mode, aug
        self.pos_norm = pos_norm
        self.extra = extra or {}
        self.merge_of = {(k[0], k[1][1]): k for k in self.extra if k[1][0] == "merge"}

    def sample(self, rng, pair, train):
        from model import image_corners
        A, B = self.caps[pair["a"]], self.caps[pair["b"]]
        fa, fb = list(A.fruitlets), list(B.fruitlets)
        ka, kb = [(A.name, f.mask_id) for f in fa], [(B.name, f.mask_id) for f in fb]
        if not train:
            fa, fb = select_tokens(fa, self.T), select_tokens(fb, self.T)
            ka = [(A.name, f.mask_id) for f in fa]
            kb = [(B.name, f.mask_id) for f in fb]
            ca = [f.points for f in fa]
            cb = [f.points for f in fb]
            flip = False
        else:
            if self.extra:
                fa = merge_split(rng, A.name, fa, self.extra, self.merge_of, self.aug)
                fb = merge_split(rng, B.name, fb, self.extra, self.merge_of, self.aug)
                ka, kb = [(A.name, f.mask_id) for f in fa], [(B.name, f.mask_id) for f in fb]
            if rng.random() < self.aug["swap_p"]:
                fa, fb, ka, kb = fb, fa, kb, ka
            ia = rng.permutation(len(fa))[: self.T]
            ib = rng.permutation(len(fb))[: self.T]
            if len(ia) > 3 and rng.random() < self.aug["drop_fruitlet_p"]:
                ia = np.delete(ia, rng.integers(len(ia)))
            fa, ka = [fa[i] for i in ia], [ka[i] for i in ia]
            fb, kb = [fb[i] for i in ib], [kb[i] for i in ib]
            flip = rng.random() < self.aug["flip_p"]
            grow = [1.0, 1.0]
            if self.aug.get("growth", 0.0) > 0:  # more growth between the days than the pair has
                grow[int(rng.integers(2))] = 1.0 + rng.uniform(0.0, self.aug["growth"])
            scale = 1.0
            if self.aug.get("pair_log_scale", 0.0) > 0:  # a plant of another size: positions scale, shapes do not
                scale = math.exp(rng.uniform(-self.aug["pair_log_scale"], self.aug["pair_log_scale"]))
            ca = augment_image(rng, [f.points for f in fa], flip, self.aug, grow[0], scale)
            cb = augment_image(rng, [f.points for f in fb], flip, self.aug, grow[1], scale)
        cor_a = image_corners(ca, self.pos_mode, self.pos_norm)
        cor_b = image_corners(cb, self.pos_mode, self.pos_norm)
        m0, m1 = gt_matches([f.fruitlet_id for f in fa], [f.fruitlet_id for f in fb])
        return {"keys": (ka, kb), "corners": (cor_a, cor_b), "m": (m0, m1), "flip": flip,
                "clouds": (ca, cb), "day_gap": pair["day_gap"]}
