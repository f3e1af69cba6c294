"""The association model (paper Sec. III-B..III-E), names as in the paper.

    ShapeEncoder      sparse voxel conv encoder -> shape descriptor d_i (256)
    ShapeDecoder      generative decoder with per-level occupancy classifiers (pre-training only)
    PositionalEncoder 2-layer MLP on the PCA box corners -> p_i (d)
    TransformerLayer  self-attention block (shared by both images) then cross-attention block
    MatchAssignment   projection + score matrix, matchability, log dual-softmax (partial assignment)
    FruitletMatcher   the inference model: token = Linear(d_i) + p_i, 4 layers, one head per layer

MODEL.md is the written specification of every op in this file; keep both in step.
"""
import math

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

import sparse

MAX_TOKENS = 12
VOXEL_SIZE = 0.03
NEG = -1.0e9          # additive mask value: exp(NEG - max) == 0 exactly in fp32

DEFAULT_CONFIG = {
    "d_model": 256,
    "n_heads": 8,
    "n_layers": 4,
    "ffn_mult": 2,
    "dropout": 0.1,
    "max_tokens": MAX_TOKENS,
    "voxel_size": VOXEL_SIZE,
    "shape_dim": 256,
    "encoder_channels": [16, 32, 64, 128, 256],
    "decoder_channels": [64, 32, 16, 16],
    "pos_mode": "median_z",     # "median_z": 4 corners at the median 3rd PCA coordinate (stereo)
                                # "box": the 8 corners of the full PCA box (laser clouds)
    "pos_scale": 20.0,          # corners (metres) are multiplied by this before the MLP
    "pos_norm": "none",         # "image_rms": each image's corners divided by image_scale() first
                                # (plants of other sizes: the scans' positional descriptor)
    "use_shape": True,
    "use_pos": True,
    "layernorm_eps": 1e-5,
}


def pos_dim(cfg):
    return 12 if cfg["pos_mode"] == "median_z" else 24


# ----------------------------------------------------------------------------------------------
# Geometry (float64 numpy; the values handed to the networks are then cast to float32)
# ----------------------------------------------------------------------------------------------

def pca_frame(points):
    """Mean and right-handed principal axes of a cloud [n,3] (float64).

    Returns mu [3], E [3,3] with columns e1, e2, e3 ordered by decreasing eigenvalue of the
    covariance (1/n) sum (p-mu)(p-mu)^T. Sign convention: e1 and e2 are flipped so that their
    component of largest absolute value is positive (first such component on exact ties);
    e3 = e1 x e2."""
    p = np.asarray(points, dtype=np.float64)
    mu = p.mean(0)
    x = p - mu
    cov = x.T @ x / p.shape[0]
    w, v = np.linalg.eigh(cov)                 # ascending
    e1, e2 = v[:, 2].copy(), v[:, 1].copy()
    for e in (e1, e2):
        if e[int(np.argmax(np.abs(e)))] < 0:
            e *= -1.0
    e3 = np.cross(e1, e2)
    return mu, np.stack([e1, e2, e3], 1)


def shape_normalize(points):
    """Centre at the mean, scale by 1/r with r = max |(p - mu) . e1| (no rotation). float64."""
    p = np.asarray(points, dtype=np.float64)
    mu, E = pca_frame(p)
    x = p - mu
    r = float(np.max(np.abs(x @ E[:, 0])))
    if not r > 0.0:
        r = 1.0
    return x / r


def voxelize(clouds, voxel_size=VOXEL_SIZE):
    """List of clouds (metres) -> stride-1 SparseTensor with feature 1.0 per unique voxel;
    batch index b = position in the list. coords = floor(((p - mu) / r) / voxel_size)."""
    cs = []
    for b, pts in enumerate(clouds):
        u = shape_normalize(pts)
        c = np.floor(u / voxel_size).astype(np.int64)
        cs.append(np.concatenate([np.full((c.shape[0], 1), b, np.int64), c], 1))
    coords = torch.from_numpy(np.concatenate(cs, 0)) if cs else torch.zeros(0, 4, dtype=torch.int64)
    assert coords[:, 1:].abs().max().item() < sparse.COORD_LIMIT if len(coords) else True
    coords, keys = sparse.sorted_unique_coords(coords)
    return sparse.SparseTensor(torch.ones(coords.shape[0], 1), coords, 1, keys)


def position_corners(points, mode="median_z"):
    """PCA box corners of a cloud (metres, per-image centred frame) -> float64 [12] or [24].

    In the PCA frame q = (p - mu) E: x-/x+ = min/max q1, y-/y+ = min/max q2,
    z_med = median q3 (mean of the two middle values for even n). Corners, in this order:
      median_z: (x-,y-), (x-,y+), (x+,y-), (x+,y+), all at z_med      -> 4 x 3
      box     : index ix*4 + iy*2 + iz over (x-,x+), (y-,y+), (z-,z+) -> 8 x 3
    are mapped back with c = mu + E q and flattened row-major (c0.x, c0.y, c0.z, c1.x, ...).
    As a set the corners do not depend on the eigenvector signs; their order does, hence the
    sign convention of pca_frame."""
    p = np.asarray(points, dtype=np.float64)
    mu, E = pca_frame(p)
    q = (p - mu) @ E
    xs = (q[:, 0].min(), q[:, 0].max())
    ys = (q[:, 1].min(), q[:, 1].max())
    if mode == "median_z":
        zs = [float(np.median(q[:, 2]))]
        box = [(x, y, zs[0]) for x in xs for y in ys]
    elif mode == "box":
        zs = (q[:, 2].min(), q[:, 2].max())
        box = [(x, y, z) for x in xs for y in ys for z in zs]
    else:
        raise ValueError("pos_mode must be median_z or box, not %r" % mode)
    box = np.asarray(box, dtype=np.float64)
    return (mu[None, :] + box @ E.T).reshape(-1)


def read_checkpoint(path):
    """A pretrain.py / train.py checkpoint (.pt), or an exported model or shared encoder file
    (.safetensors, its shared encoder file resolved) as {"state_dict": tensors}."""
    if path.endswith(".safetensors"):
        import safetensors_io
        return {"state_dict": safetensors_io.load_model(path)[0]}
    return torch.load(path)


def sub_state(state_dict, prefix):
    """The tensors of one submodule ("shape_encoder.", "shape_decoder.") with the prefix cut."""
    return {k[len(prefix):]: v for k, v in state_dict.items() if k.startswith(prefix)}


def image_scale(clouds):
    """RMS distance from the origin of all points of an image's clouds (the image's centred
    frame; the clouds the matcher gets, after the token selection): the plant's size."""
    n = sum(len(c) for c in clouds)
    ss = sum(float(np.sum(np.square(np.asarray(c, np.float64)))) for c in clouds)
    s = math.sqrt(ss / n) if n else 0.0
    return s if s > 0 else 1.0


def image_corners(clouds, mode="median_z", norm="none"):
    """position_corners of each cloud of one image; with norm "image_rms" divided by the
    image's image_scale(), so that plants of any size give corners of the same magnitude."""
    cor = [position_corners(c, mode) for c in clouds]
    if norm == "image_rms":
        s = image_scale(clouds)
        cor = [c / s for c in cor]
    elif norm != "none":
        raise ValueError("pos_norm must be none or image_rms, not %r" % norm)
    return cor


# ----------------------------------------------------------------------------------------------
# Shape encoder / decoder
# ----------------------------------------------------------------------------------------------

def _conv_weight(k3, cin, cout):
    return nn.Parameter(torch.randn(k3, cin, cout) * math.sqrt(2.0 / (k3 * cin)))


class SparseConv(nn.Module):
    """weight [K^3, Cin, Cout], bias [Cout]."""

    def __init__(self, cin, cout, K, stride=1):
        super().__init__()
        self.K, self.stride = K, stride
        self.weight = _conv_weight(K ** 3, cin, cout)
        self.bias = nn.Parameter(torch.zeros(cout))

    def forward(self, x):
        return sparse.conv(x, self.weight, self.bias, self.K, self.stride)


class SparseConvTranspose(nn.Module):
    """Generative transposed conv K=2 stride 2: weight [8, Cin, Cout], bias [Cout]."""

    def __init__(self, cin, cout):
        super().__init__()
        self.weight = nn.Parameter(torch.randn(8, cin, cout) * math.sqrt(2.0 / cin))
        self.bias = nn.Parameter(torch.zeros(cout))

    def forward(self, x):
        return sparse.conv_transpose_generative(x, self.weight, self.bias)


class EncoderBlock(nn.Module):
    def __init__(self, cin, cout):
        super().__init__()
        self.down = SparseConv(cin, cout, 2, 2)
        self.conv = SparseConv(cout, cout, 3, 1)

    def forward(self, x):
        return sparse.relu(self.conv(sparse.relu(self.down(x))))


class ShapeEncoder(nn.Module):
    """stem conv K=3 (1->channels[0]) + ReLU; then one block per further entry of channels,
    [conv K=2 s2 + ReLU, conv K=3 + ReLU] (default 32,64,128,256); descriptor = mean over the
    fruitlet's voxels of the last level (tensor stride 2^(len(channels)-1), 16 by default)."""

    def __init__(self, channels=(16, 32, 64, 128, 256)):
        super().__init__()
        self.stem = SparseConv(1, channels[0], 3, 1)
        self.blocks = nn.ModuleList(EncoderBlock(channels[i], channels[i + 1]) for i in range(len(channels) - 1))

    def forward(self, x, n_batch):
        h = sparse.relu(self.stem(x))
        for blk in self.blocks:
            h = blk(h)
        return sparse.batch_mean(h, n_batch), h


class DecoderBlock(nn.Module):
    def __init__(self, cin, cout):
        super().__init__()
        self.up = SparseConvTranspose(cin, cout)
        self.conv = SparseConv(cout, cout, 3, 1)
        self.classifier = nn.Linear(cout, 1)
        nn.init.constant_(self.classifier.bias, -3.0)   # start by pruning almost everything

    def forward(self, x):
        h = sparse.relu(self.conv(sparse.relu(self.up(x))))
        return h, self.classifier(h.F).squeeze(1)


class ShapeDecoder(nn.Module):
    """Reconstructs the voxels from the descriptor: starts at the encoder's coarsest coordinates
    (stride 16) with every voxel's feature = the fruitlet's descriptor d_i, then 4 blocks
    (generative up K=2 + ReLU, conv K=3 + ReLU, occupancy logit Linear(C->1)); after each level,
    voxels with logit < 0 are pruned (kept as well when `keep` marks them ground truth)."""

    def __init__(self, cin=256, channels=(64, 32, 16, 16)):
        super().__init__()
        chans = [cin] + list(channels)
        self.blocks = nn.ModuleList(DecoderBlock(chans[i], chans[i + 1]) for i in range(4))

    def forward(self, desc, coarse, target_keys=None):
        """desc [n,256]; coarse: SparseTensor at stride 16 (only its coords are used);
        target_keys: list of 4 sorted key tensors (strides 8,4,2,1) or None.
        Returns per level (SparseTensor before pruning, logits, targets or None) and the final
        pruned SparseTensor."""
        x = sparse.SparseTensor(desc[coarse.C[:, 0]], coarse.C, coarse.stride, coarse.keys)
        levels = []
        for li, blk in enumerate(self.blocks):
            h, logit = blk(x)
            keep = logit >= 0
            tgt = None
            if target_keys is not None:
                tgt = sparse.lookup(target_keys[li], h.keys) >= 0
                # training only: at most half as many false positives survive as there are
                # ground-truth voxels (the highest logits), so an untrained classifier
                # cannot blow the next level up 8-fold
                fp = keep & ~tgt
                n_gt = int(tgt.sum())
                n_fp = n_gt // 2
                if int(fp.sum()) > n_fp:
                    cand = torch.nonzero(fp).squeeze(1)
                    top = torch.topk(logit.detach()[cand], n_fp).indices
                    fp = torch.zeros_like(fp)
                    fp[cand[top]] = True
                keep = fp | tgt
            levels.append((h, logit, tgt))
            x = sparse.select(h, keep)
        return levels, x


def decoder_loss(levels):
    """Mean over levels of the mean BCE (occupancy logit vs target) over the level's voxels."""
    losses = [F.binary_cross_entropy_with_logits(lg, t.float()) for _, lg, t in levels]
    return sum(losses) / len(losses), [float(l) for l in losses]


def target_keys_for(x):
    """Ground-truth occupancy keys of a stride-1 SparseTensor at strides 8, 4, 2, 1."""
    return [sparse.downsample_keys(x.C, s) for s in (8, 4, 2)] + [x.keys]


# ----------------------------------------------------------------------------------------------
# Positional encoder and transformer
# ----------------------------------------------------------------------------------------------

class PositionalEncoder(nn.Module):
    """p = fc2(ReLU(fc1(pos_scale * corners)))."""

    def __init__(self, n_in, d, pos_scale):
        super().__init__()
        self.pos_scale = pos_scale
        self.fc1 = nn.Linear(n_in, d)
        self.fc2 = nn.Linear(d, d)

    def forward(self, corners):
        return self.fc2(torch.relu(self.fc1(corners * self.pos_scale)))


class Attention(nn.Module):
    """Multi-head attention: head h uses channels [h*dh, (h+1)*dh) of q, k, v."""

    def __init__(self, d, n_heads):
        super().__init__()
        self.h = n_heads
        self.q = nn.Linear(d, d)
        self.k = nn.Linear(d, d)
        self.v = nn.Linear(d, d)
        self.out = nn.Linear(d, d)

    def forward(self, x, ctx, ctx_valid):
        B, T, d = x.shape
        S = ctx.shape[1]
        dh = d // self.h
        q = self.q(x).view(B, T, self.h, dh).transpose(1, 2)        # [B,h,T,dh]
        k = self.k(ctx).view(B, S, self.h, dh).transpose(1, 2)
        v = self.v(ctx).view(B, S, self.h, dh).transpose(1, 2)
        s = (q @ k.transpose(2, 3)) / math.sqrt(dh)
        s = s.masked_fill(~ctx_valid[:, None, None, :], NEG)
        a = torch.softmax(s, -1)
        o = (a @ v).transpose(1, 2).reshape(B, T, d)
        return self.out(o)


class FeedForward(nn.Module):
    def __init__(self, d, mult):
        super().__init__()
        self.fc1 = nn.Linear(d, mult * d)
        self.fc2 = nn.Linear(mult * d, d)

    def forward(self, x):
        return self.fc2(F.gelu(self.fc1(x), approximate="tanh"))


class TransformerBlock(nn.Module):
    """Pre-norm: x = x + drop(Attn(LN1(x), LN1(ctx))); x = x + drop(FFN(LN2(x)))."""

    def __init__(self, d, n_heads, mult, dropout, eps):
        super().__init__()
        self.norm1 = nn.LayerNorm(d, eps=eps)
        self.attn = Attention(d, n_heads)
        self.norm2 = nn.LayerNorm(d, eps=eps)
        self.ffn = FeedForward(d, mult)
        self.drop = nn.Dropout(dropout)

    def forward(self, x, ctx, ctx_valid):
        x = x + self.drop(self.attn(self.norm1(x), self.norm1(ctx), ctx_valid))
        return x + self.drop(self.ffn(self.norm2(x)))


class TransformerLayer(nn.Module):
    """Self-attention block (one set of weights for both images), then the cross-attention block
    (its own weights) in both directions, both computed from the self-attended features."""

    def __init__(self, d, n_heads, mult, dropout, eps):
        super().__init__()
        self.self_block = TransformerBlock(d, n_heads, mult, dropout, eps)
        self.cross_block = TransformerBlock(d, n_heads, mult, dropout, eps)

    def forward(self, xa, xb, va, vb):
        B = xa.shape[0]
        x = torch.cat([xa, xb], 0)
        v = torch.cat([va, vb], 0)
        x = self.self_block(x, x, v)
        ctx = torch.cat([x[B:], x[:B]], 0)
        vctx = torch.cat([vb, va], 0)
        x = self.cross_block(x, ctx, vctx)
        return x[:B], x[B:]


class MatchAssignment(nn.Module):
    """S_ij = <W a_i + b, W b_j + b> / sqrt(d); z = w.x + c;
    P_ij = log_softmax_j(S)_ij + log_softmax_i(S)_ij + logsigmoid(zA_i) + logsigmoid(zB_j);
    dustbins logsigmoid(-zA_i) (column T), logsigmoid(-zB_j) (row T)."""

    def __init__(self, d):
        super().__init__()
        self.final_proj = nn.Linear(d, d)
        self.matchability = nn.Linear(d, 1)

    def forward(self, xa, xb, va, vb):
        B, Ta, d = xa.shape
        Tb = xb.shape[1]
        ma = self.final_proj(xa)
        mb = self.final_proj(xb)
        s = (ma @ mb.transpose(1, 2)) / math.sqrt(d)                 # [B,Ta,Tb]
        za = self.matchability(xa).squeeze(-1)
        zb = self.matchability(xb).squeeze(-1)
        lsm_j = torch.log_softmax(s.masked_fill(~vb[:, None, :], NEG), 2)
        lsm_i = torch.log_softmax(s.masked_fill(~va[:, :, None], NEG), 1)
        p = lsm_j + lsm_i + F.logsigmoid(za)[:, :, None] + F.logsigmoid(zb)[:, None, :]
        out = s.new_zeros(B, Ta + 1, Tb + 1)
        out[:, :Ta, :Tb] = p
        out[:, :Ta, Tb] = F.logsigmoid(-za)
        out[:, Ta, :Tb] = F.logsigmoid(-zb)
        valid = torch.zeros(B, Ta + 1, Tb + 1, dtype=torch.bool)
        valid[:, :Ta, :Tb] = va[:, :, None] & vb[:, None, :]
        valid[:, :Ta, Tb] = va
        valid[:, Ta, :Tb] = vb
        return out.masked_fill(~valid, 0.0), s


class FruitletMatcher(nn.Module):
    """The inference model. forward takes per-pair padded inputs:
        shape_desc [B,2,T,256] (may be None when use_shape is False)
        corners    [B,2,T,12|24] (may be None when use_pos is False)
        counts     [B,2] int (valid tokens per image, the first counts[b,i] of T)
    and returns the list over layers of log-assignment matrices [B,T+1,T+1]."""

    def __init__(self, cfg):
        super().__init__()
        self.cfg = dict(cfg)
        d = cfg["d_model"]
        if cfg["use_shape"]:
            self.shape_encoder = ShapeEncoder(cfg["encoder_channels"])
            self.shape_proj = nn.Linear(cfg["shape_dim"], d)
        if cfg["use_pos"]:
            self.positional_encoder = PositionalEncoder(pos_dim(cfg), d, cfg["pos_scale"])
        self.layers = nn.ModuleList(
            TransformerLayer(d, cfg["n_heads"], cfg["ffn_mult"], cfg["dropout"], cfg["layernorm_eps"])
            for _ in range(cfg["n_layers"]))
        self.match_assignment = nn.ModuleList(MatchAssignment(d) for _ in range(cfg["n_layers"]))

    def tokens(self, shape_desc, corners):
        x = 0.0
        if self.cfg["use_shape"]:
            x = x + self.shape_proj(shape_desc)
        if self.cfg["use_pos"]:
            x = x + self.positional_encoder(corners)
        return x

    def forward(self, shape_desc, corners, counts, all_layers=True):
        x = self.tokens(shape_desc, corners)                           # [B,2,T,d]
        T = x.shape[2]
        ar = torch.arange(T)
        va = ar[None, :] < counts[:, 0:1]
        vb = ar[None, :] < counts[:, 1:2]
        xa, xb = x[:, 0], x[:, 1]
        outs = []
        for li, (layer, head) in enumerate(zip(self.layers, self.match_assignment)):
            xa, xb = layer(xa, xb, va, vb)
            if all_layers or li == len(self.layers) - 1:
                outs.append(head(xa, xb, va, vb)[0])
        return outs

    def encode_shapes(self, clouds, chunk=256):
        """Shape descriptors [n,256] for a list of clouds (eval mode, no grad outside)."""
        outs = []
        for i in range(0, len(clouds), chunk):
            part = clouds[i:i + chunk]
            d, _ = self.shape_encoder(voxelize(part, self.cfg["voxel_size"]), len(part))
            outs.append(d)
        return torch.cat(outs, 0) if outs else torch.zeros(0, self.cfg["shape_dim"])


# ----------------------------------------------------------------------------------------------
# Loss and matches
# ----------------------------------------------------------------------------------------------

def match_loss(log_assign_layers, m0, m1):
    """LightGlue NLL per layer, averaged over layers.
    m0 [B,T]: index in B of the match of A's token i, -1 unmatched, -2 padding; m1 likewise.
    Per pair: -(mean_{(i,j) in M} P_ij + 0.5 mean_{i unmatched} P_iT + 0.5 mean_{j unmatched} P_Tj),
    an empty set contributing 0; then the mean over pairs."""
    B, T = m0.shape
    total = 0.0
    for P in log_assign_layers:
        inner = P[:, :T, :T]
        matched = m0 >= 0
        gathered = torch.gather(inner, 2, m0.clamp(min=0)[:, :, None]).squeeze(2)
        n_m = matched.sum(1)
        l_m = (gathered * matched).sum(1) / n_m.clamp(min=1)
        ua = m0 == -1
        ub = m1 == -1
        l_a = (P[:, :T, T] * ua).sum(1) / ua.sum(1).clamp(min=1)
        l_b = (P[:, T, :T] * ub).sum(1) / ub.sum(1).clamp(min=1)
        total = total + (-(l_m + 0.5 * l_a + 0.5 * l_b)).mean()
    return total / len(log_assign_layers)


def optimal_assignment(cost):
    """Minimum-cost one-to-one assignment of a rows x cols cost matrix (Hungarian, potentials;
    as pipeline/assoc/hungarian.cpp): per row its column, or -1 where rows outnumber columns."""
    cost = np.asarray(cost, dtype=np.float64)
    rows, cols = cost.shape
    if rows == 0 or cols == 0:
        return np.full(rows, -1, dtype=np.int64)
    t = rows > cols
    c = cost.T if t else cost
    n, m = c.shape
    u, v = np.zeros(n + 1), np.zeros(m + 1)
    p, way = np.zeros(m + 1, dtype=np.int64), np.zeros(m + 1, dtype=np.int64)
    for i in range(1, n + 1):
        p[0], j0 = i, 0
        minv, used = np.full(m + 1, np.inf), np.zeros(m + 1, dtype=bool)
        while True:
            used[j0] = True
            i0, delta, j1 = p[j0], np.inf, 0
            for j in range(1, m + 1):
                if used[j]:
                    continue
                cur = c[i0 - 1, j - 1] - u[i0] - v[j]
                if cur < minv[j]:
                    minv[j], way[j] = cur, j0
                if minv[j] < delta:
                    delta, j1 = minv[j], j
            for j in range(m + 1):
                if used[j]:
                    u[p[j]] += delta
                    v[j] -= delta
                else:
                    minv[j] -= delta
            j0 = j1
            if p[j0] == 0:
                break
        while j0:
            j1 = way[j0]
            p[j0] = p[j1]
            j0 = j1
    out = np.full(rows, -1, dtype=np.int64)
    for j in range(1, m + 1):
        if p[j]:
            if t:
                out[j - 1] = p[j] - 1
            else:
                out[p[j] - 1] = j - 1
    return out


ASSIGNMENTS = ("mutual", "optimal")


def assignment_of(cfg):
    """A config's assignment rule: "mutual" where it names none (every card before the rule)."""
    return cfg.get("assignment", "mutual")


def views_of(cfg):
    """The headings (degrees about the vertical) a pair is matched from, its log assignments
    averaged before the assignment rule (config.view_rotations_deg; [0]: the pair as it is)."""
    return [float(d) for d in cfg.get("view_rotations_deg") or [0.0]]


def turned_about_z(points, deg):
    """A cloud [n,3] turned about the z axis through the origin by deg, in float64 and rounded
    to float32 as the runtime does (Matcher::Run's views)."""
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    p = np.asarray(points, np.float64)
    return np.stack([c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1], p[:, 2]], 1).astype(np.float32)


def assign_matches(P, na, nb, threshold, rule="mutual"):
    """The matches of one pair under the model card's assignment rule: "mutual" (the paper's:
    mutual argmax, filter_matches) or "optimal" (the one-to-one assignment of largest total log
    assignment over the valid block, optimal_assignment); either keeps a pair where exp(P_ij) >
    threshold. Returns m0 [na], m1 [nb], scores0 [na]."""
    if rule == "mutual":
        return filter_matches(P, na, nb, threshold)
    if rule != "optimal":
        raise ValueError("assignment %r is not one of %s" % (rule, ASSIGNMENTS))
    m0 = torch.full((na,), -1, dtype=torch.int64)
    m1 = torch.full((nb,), -1, dtype=torch.int64)
    sc = torch.zeros(na)
    if na == 0 or nb == 0:
        return m0, m1, sc
    blk = P[:na, :nb].double()
    col = optimal_assignment(-blk.numpy())
    for i in range(na):
        j = int(col[i])
        if j >= 0:
            s = math.exp(float(blk[i, j]))
            if s > threshold:
                m0[i], m1[j], sc[i] = j, i, s
    return m0, m1, sc


def filter_matches(P, na, nb, threshold):
    """Mutual argmax over the valid block P[:na,:nb] (first index on ties), kept where
    exp(P_ij) > threshold. Returns m0 [na] (index in B or -1), m1 [nb], scores0 [na]."""
    m0 = torch.full((na,), -1, dtype=torch.int64)
    m1 = torch.full((nb,), -1, dtype=torch.int64)
    sc = torch.zeros(na)
    if na == 0 or nb == 0:
        return m0, m1, sc
    blk = P[:na, :nb]
    best_j = torch.argmax(blk, 1)
    best_i = torch.argmax(blk, 0)
    for i in range(na):
        j = int(best_j[i])
        if int(best_i[j]) == i:
            s = math.exp(float(blk[i, j]))
            if s > threshold:
                m0[i], m1[j], sc[i] = j, i, s
    return m0, m1, sc
