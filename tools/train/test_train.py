"""Tests of the training code: sparse conv against dense references, the assignment maths, a
few pre-training and matcher steps on a tiny synthetic dataset, export -> reload.

    /usr/bin/python3 -m unittest discover -s tools/train -p 'test_*.py'
"""
import json
import math
import os
import shutil
import sys
import tempfile
import unittest

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import runtime_setup  # noqa: E402
import data  # noqa: E402
import evaluate as E  # noqa: E402
import export as X  # noqa: E402
import model as M  # noqa: E402
import safetensors_io  # noqa: E402
import sparse  # noqa: E402
import synthetic  # noqa: E402
import train as TR  # noqa: E402
import trackplant as TP  # noqa: E402
import pretrain as PT  # noqa: E402

runtime_setup.setup()


def random_sparse(n_batch=3, n=60, lo=-5, hi=6, cin=3, stride=1, seed=1):
    g = torch.Generator().manual_seed(seed)
    cs = []
    for b in range(n_batch):
        c = torch.randint(lo, hi, (n, 3), generator=g) * stride
        cs.append(torch.cat([torch.full((n, 1), b), c], 1))
    C, keys = sparse.sorted_unique_coords(torch.cat(cs))
    f = torch.randn(len(C), cin, generator=g, dtype=torch.float64)
    return sparse.SparseTensor(f, C, stride, keys)


def to_dense(x, lo, D, stride=1):
    n_batch = int(x.C[:, 0].max()) + 1
    d = torch.zeros(n_batch, x.F.shape[1], D, D, D, dtype=x.F.dtype)
    g = (x.C[:, 1:] - lo) // stride
    d[x.C[:, 0], :, g[:, 2], g[:, 1], g[:, 0]] = x.F
    return d


def dense_weight(W, K):
    """[K^3, Cin, Cout] with k = (kz*K+ky)*K+kx -> conv3d layout [Cout, Cin, kz, ky, kx]."""
    return W.reshape(K, K, K, W.shape[1], W.shape[2]).permute(4, 3, 0, 1, 2)


class SparseConvTest(unittest.TestCase):
    def test_stride1_matches_dense_conv3d(self):
        x = random_sparse()
        W = torch.randn(27, 3, 4, dtype=torch.float64)
        b = torch.randn(4, dtype=torch.float64)
        y = sparse.conv(x, W, b, 3, 1)
        self.assertTrue(torch.equal(y.C, x.C))
        lo, D = -6, 14
        ref = F.conv3d(to_dense(x, lo, D), dense_weight(W, 3), b, padding=1)
        g = y.C[:, 1:] - lo
        ref = ref[y.C[:, 0], :, g[:, 2], g[:, 1], g[:, 0]]
        self.assertLess((ref - y.F).abs().max().item(), 1e-10)

    def test_stride1_at_tensor_stride2_matches_dilated_conv3d(self):
        x = random_sparse(stride=2, seed=3)
        W = torch.randn(27, 3, 2, dtype=torch.float64)
        y = sparse.conv(x, W, None, 3, 1)
        lo, D = -12, 14
        ref = F.conv3d(to_dense(x, lo, D, 2), dense_weight(W, 3), None, padding=1)
        g = (y.C[:, 1:] - lo) // 2
        ref = ref[y.C[:, 0], :, g[:, 2], g[:, 1], g[:, 0]]
        self.assertLess((ref - y.F).abs().max().item(), 1e-10)

    def test_stride2_matches_dense_conv3d(self):
        x = random_sparse(seed=2)
        W = torch.randn(8, 3, 5, dtype=torch.float64)
        b = torch.randn(5, dtype=torch.float64)
        y = sparse.conv(x, W, b, 2, 2)
        self.assertEqual(y.stride, 2)
        # output coordinates: unique(floor(c/2)*2)
        c = x.C.clone()
        c[:, 1:] = torch.div(c[:, 1:], 2, rounding_mode="floor") * 2
        self.assertTrue(torch.equal(y.C, torch.unique(c, dim=0)))
        lo, D = -6, 14        # lo even: the dense stride-2 windows start at multiples of 2
        ref = F.conv3d(to_dense(x, lo, D), dense_weight(W, 2), b, stride=2)
        g = (y.C[:, 1:] - lo) // 2
        ref = ref[y.C[:, 0], :, g[:, 2], g[:, 1], g[:, 0]]
        self.assertLess((ref - y.F).abs().max().item(), 1e-10)

    def test_generative_transpose_matches_conv_transpose3d(self):
        x = random_sparse(stride=2, seed=4, cin=3)
        W = torch.randn(8, 3, 2, dtype=torch.float64)
        b = torch.randn(2, dtype=torch.float64)
        y = sparse.conv_transpose_generative(x, W, b)
        self.assertEqual(len(y), 8 * len(x))
        self.assertEqual(y.stride, 1)
        self.assertTrue(bool((y.keys[1:] > y.keys[:-1]).all()))
        lo, D = -10, 12
        wt = W.reshape(2, 2, 2, 3, 2).permute(3, 4, 0, 1, 2)      # [Cin, Cout, kz, ky, kx]
        ref = F.conv_transpose3d(to_dense(x, lo, D, 2), wt, b, stride=2)
        g = y.C[:, 1:] - lo
        ref = ref[y.C[:, 0], :, g[:, 2], g[:, 1], g[:, 0]]
        self.assertLess((ref - y.F).abs().max().item(), 1e-10)

    def test_gather_gemm_gradients(self):
        x = random_sparse(n_batch=2, n=25, lo=-3, hi=3, cin=2, seed=5)
        f = x.F.clone().requires_grad_(True)
        W = torch.randn(27, 2, 3, dtype=torch.float64, requires_grad=True)
        km = sparse.kernel_map(x.keys, x.keys, 3, 1)
        self.assertTrue(torch.autograd.gradcheck(lambda f, W: sparse.gather_gemm(f, km, W, None), (f, W)))

    def test_kernel_offset_order(self):
        off = sparse.kernel_offsets(3, 2)
        self.assertEqual(off[0].tolist(), [-2, -2, -2])
        self.assertEqual(off[1].tolist(), [0, -2, -2])          # x fastest
        self.assertEqual(off[3].tolist(), [-2, 0, -2])
        self.assertEqual(off[9].tolist(), [-2, -2, 0])
        self.assertEqual(sparse.kernel_offsets(2, 4)[5].tolist(), [4, 0, 4])


class GeometryTest(unittest.TestCase):
    def test_corners_order_signs_and_equivariance(self):
        rng = np.random.default_rng(0)
        p = rng.normal(size=(301, 3)) * np.array([0.006, 0.003, 0.001]) + np.array([0.01, -0.02, 0.3])
        c = M.position_corners(p).reshape(4, 3)
        mu, E_ = M.pca_frame(p)
        q = (c - mu) @ E_
        self.assertLess(q[0, 0], q[2, 0])                   # x- before x+
        self.assertLess(q[0, 1], q[1, 1])                   # y- before y+
        self.assertAlmostEqual(q[0, 2], float(np.median((p - mu) @ E_[:, 2])), places=12)
        for e in (E_[:, 0], E_[:, 1]):                       # sign convention
            self.assertGreater(e[np.argmax(np.abs(e))], 0)
        # rigid motion: the corner set moves with the cloud
        R = data.random_rotation(rng, 40.0)
        t = np.array([0.1, 0.2, -0.05])
        c2 = M.position_corners(p @ R.T + t).reshape(4, 3)
        moved = c @ R.T + t
        d = np.linalg.norm(moved[:, None] - c2[None], axis=2).min(1)
        self.assertLess(d.max(), 1e-9)
        self.assertEqual(M.position_corners(p, "box").shape, (24,))

    def test_image_rms_corners_do_not_depend_on_the_plant_size(self):
        rng = np.random.default_rng(4)
        clouds = [rng.normal(size=(50, 3)) * 0.05 + rng.normal(size=3) * 0.2 for _ in range(4)]
        a = M.image_corners(clouds, "box", "image_rms")
        b = M.image_corners([c * 3.0 for c in clouds], "box", "image_rms")
        for x, y in zip(a, b):
            np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-12)
        s = M.image_scale(clouds)
        np.testing.assert_allclose(s, math.sqrt(np.mean(np.sum(np.concatenate(clouds) ** 2, 1))))
        np.testing.assert_allclose(a[0] * s, M.position_corners(clouds[0], "box"))

    def test_shape_normalisation(self):
        rng = np.random.default_rng(1)
        p = rng.normal(size=(200, 3)) * np.array([0.004, 0.002, 0.001]) + 0.3
        u = M.shape_normalize(p)
        _, E_ = M.pca_frame(p)
        self.assertAlmostEqual(float(np.abs(u @ E_[:, 0]).max()), 1.0, places=12)
        self.assertLess(np.abs(u.mean(0)).max(), 1e-12)
        x = M.voxelize([p, p[:50]])
        self.assertEqual(x.F.shape[1], 1)
        self.assertTrue(bool((x.keys[1:] > x.keys[:-1]).all()))
        self.assertEqual(len(x), len(np.unique(np.floor(u / 0.03), axis=0)) + int((x.C[:, 0] == 1).sum()))


class AssignmentTest(unittest.TestCase):
    def setUp(self):
        torch.manual_seed(0)
        self.cfg = dict(M.DEFAULT_CONFIG, d_model=32, n_heads=4, n_layers=2, dropout=0.0)
        self.cfg["use_shape"] = False
        self.net = M.FruitletMatcher(self.cfg).eval()

    def test_log_assignment_rows_cols_and_padding(self):
        T = 12
        cor = torch.randn(2, 2, T, 12) * 0.5
        counts = torch.tensor([[5, 7], [12, 3]])
        with torch.no_grad():
            P = self.net(None, cor, counts)[-1]
        head = self.net.match_assignment[-1]
        for b in range(2):
            na, nb = int(counts[b, 0]), int(counts[b, 1])
            # the valid block does not depend on the padding
            with torch.no_grad():
                Pt = self.net(None, cor[b:b + 1, :, :max(na, nb)], counts[b:b + 1])[-1][0]
            m = max(na, nb)
            self.assertLess((Pt[:na, :nb] - P[b, :na, :nb]).abs().max().item(), 1e-5)
            self.assertLess((Pt[:na, m] - P[b, :na, T]).abs().max().item(), 1e-5)
            blk = P[b, :na, :nb].exp()
            dust_a = P[b, :na, T].exp()
            dust_b = P[b, T, :nb].exp()
            self.assertTrue(bool((blk.sum(1) + dust_a <= 1 + 1e-5).all()))
            self.assertTrue(bool((blk.sum(0) + dust_b <= 1 + 1e-5).all()))
            self.assertEqual(float(P[b, na:T, :].abs().sum()), 0.0)
            self.assertEqual(float(P[b, :T, nb:T].abs().sum()), 0.0)
        # against the formula sigma_i sigma_j softmax_j softmax_i on random features
        xa, xb = torch.randn(1, 4, 32), torch.randn(1, 3, 32)
        with torch.no_grad():
            P2, S = head(xa, xb, torch.ones(1, 4, dtype=torch.bool), torch.ones(1, 3, dtype=torch.bool))
            za = torch.sigmoid(head.matchability(xa)[0, :, 0])
            zb = torch.sigmoid(head.matchability(xb)[0, :, 0])
            ma, mb = head.final_proj(xa[0]), head.final_proj(xb[0])
            s = ma @ mb.t() / math.sqrt(32)
            ref = za[:, None] * zb[None] * torch.softmax(s, 1) * torch.softmax(s, 0)
        self.assertLess((P2[0, :4, :3].exp() - ref).abs().max().item(), 1e-6)
        self.assertLess((P2[0, :4, 3].exp() - (1 - za)).abs().max().item(), 1e-6)
        self.assertLess((P2[0, 4, :3].exp() - (1 - zb)).abs().max().item(), 1e-6)

    def test_match_rule(self):
        P = torch.full((13, 13), -10.0)
        P[0, 0] = math.log(0.9)      # mutual best, above threshold
        P[1, 1] = math.log(0.5)      # row 1 best is col 1 ...
        P[2, 1] = math.log(0.6)      # ... but col 1 prefers row 2 -> (2,1) mutual
        P[3, 2] = math.log(0.05)     # mutual but below threshold
        m0, m1, sc = M.filter_matches(P, 4, 3, 0.1)
        self.assertEqual(m0.tolist(), [0, -1, 1, -1])
        self.assertEqual(m1.tolist(), [0, 2, -1])
        self.assertAlmostEqual(float(sc[0]), 0.9, places=5)
        m0, _, _ = M.filter_matches(P, 4, 3, 0.01)
        self.assertEqual(m0.tolist(), [0, -1, 1, 2])

    def test_optimal_assignment_is_the_best_of_every_permutation(self):
        import itertools
        rng = np.random.default_rng(7)
        for rows, cols in ((4, 4), (3, 5), (5, 3), (1, 4), (6, 6)):
            C = rng.random((rows, cols))
            col = M.optimal_assignment(C)
            k = min(rows, cols)
            self.assertEqual(sorted(j for j in col if j >= 0), sorted(set(j for j in col if j >= 0)))
            self.assertEqual(sum(j >= 0 for j in col), k)
            got = sum(C[i, j] for i, j in enumerate(col) if j >= 0)
            if rows <= cols:
                best = min(sum(C[i, p[i]] for i in range(rows)) for p in itertools.permutations(range(cols), rows))
            else:
                best = min(sum(C[p[j], j] for j in range(cols)) for p in itertools.permutations(range(rows), cols))
            self.assertAlmostEqual(got, best, places=9)

    def test_optimal_rule_keeps_what_the_mutual_argmax_loses(self):
        P = torch.full((13, 13), -10.0)
        P[0, 0] = math.log(0.9)
        P[1, 1] = math.log(0.5)      # col 1 prefers row 2: no mutual pair for row 1 ...
        P[2, 1] = math.log(0.6)
        P[2, 2] = math.log(0.55)     # ... but (1,1) + (2,2) beats (2,1) alone
        m0, _, _ = M.filter_matches(P, 3, 3, 0.1)
        self.assertEqual(m0.tolist(), [0, -1, 1])
        m0, m1, sc = M.assign_matches(P, 3, 3, 0.1, "optimal")
        self.assertEqual(m0.tolist(), [0, 1, 2])
        self.assertEqual(m1.tolist(), [0, 1, 2])
        self.assertAlmostEqual(float(sc[2]), 0.55, places=5)
        m0, _, _ = M.assign_matches(P, 3, 3, 0.52, "optimal")  # the threshold still applies
        self.assertEqual(m0.tolist(), [0, -1, 2])
        with self.assertRaises(ValueError):
            M.assign_matches(P, 3, 3, 0.1, "greedy")

    def test_views_turn_about_the_vertical(self):
        self.assertEqual(M.views_of({}), [0.0])
        self.assertEqual(M.views_of({"view_rotations_deg": [-10, 0, 10]}), [-10.0, 0.0, 10.0])
        p = np.array([[1.0, 0.0, 0.3], [0.5, -2.0, -1.0]], np.float32)
        np.testing.assert_array_equal(M.turned_about_z(p, 0.0), p)  # the clouds as they are
        q = M.turned_about_z(p, 90.0)
        self.assertEqual(q.dtype, np.float32)
        np.testing.assert_allclose(q, [[0.0, 1.0, 0.3], [2.0, 0.5, -1.0]], atol=1e-6)
        np.testing.assert_allclose(M.turned_about_z(q, -90.0), p, atol=1e-6)

    def test_metrics(self):
        tp, npred, ngt, p, r, f = E.pair_prf({(0, 0), (1, 2)}, torch.tensor([0, 1, -1]))
        self.assertEqual((tp, npred, ngt), (1, 2, 2))
        self.assertAlmostEqual(f, 0.5)
        self.assertEqual(E.pair_prf(set(), torch.tensor([-1, -1]))[5], 1.0)


class TrainingTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="pomona_train_test_")
        cls.root = os.path.join(cls.dir, "ds")
        synthetic.make_dataset(cls.root, n_clusters=3, days=(0, 2, 3), seed=3)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.dir, ignore_errors=True)

    def test_io_round_trip(self):
        caps, pairs = data.load_dataset(self.root)
        self.assertTrue(pairs)
        name = pairs[0]["a"]
        ply = data.read_ply(os.path.join(self.root, "clouds", name + ".ply"))
        self.assertEqual(ply["points"].dtype, np.float32)
        self.assertIsNotNone(ply["offset"])
        self.assertTrue(set(int(i) for i in np.unique(ply["instance"])) <= set(ply["detections"]))
        self.assertLess(np.abs(ply["points"].mean(0)).max(), 1e-5)       # centred per image
        p = os.path.join(self.dir, "labels_list.json")
        with open(p, "w") as f:
            json.dump({"masks": [{"mask_id": 3, "fruitlet_id": 7}, {"id": "4", "fruitlet_id": None},
                                 {"mask_id": 5, "fruitlet_id": -1}]}, f)
        self.assertEqual(data.read_labels(p), {3: 7, 4: None, 5: None})
        m0, m1 = data.gt_matches([1, None, 2, 5], [2, 1, None])
        self.assertEqual(m0.tolist(), [1, -1, 0, -1])
        self.assertEqual(m1.tolist(), [2, 0, -1])

    def test_pretrain_loss_falls(self):
        torch.manual_seed(0)
        caps, pairs = data.load_dataset(self.root)
        clouds = PT.fruitlet_clouds(caps, pairs, "train")[:4]
        enc, dec = M.ShapeEncoder(), M.ShapeDecoder()
        opt = torch.optim.Adam(list(enc.parameters()) + list(dec.parameters()), lr=1e-3)
        losses = []
        for _ in range(7):
            loss, parts = PT.step_loss(enc, dec, clouds)
            self.assertEqual(len(parts), 4)
            opt.zero_grad()
            loss.backward()
            opt.step()
            losses.append(float(loss))
        self.assertLess(losses[-1], losses[0] * 0.95, losses)

    def test_merge_and_split_augmentation(self):
        caps, pairs = data.load_dataset(self.root)
        name = pairs[0]["a"]
        fr = caps[name].fruitlets
        extra = data.merge_split_clouds(caps, [name], min_points=5)
        pb = data.PairBatcher(caps, pairs, 12, "median_z", dict(data.MATCHER_AUG, merge_p=1.0), extra)
        rng = np.random.default_rng(0)
        merged = data.merge_split(rng, name, fr, extra, pb.merge_of, dict(merge_p=1.0))
        self.assertEqual(len(merged), len(fr) - 1)
        m = merged[-1]
        self.assertEqual(m.mask_id[0], "merge")
        parts = [f for f in fr if f.mask_id in m.mask_id[1:]]
        self.assertEqual(len(m.points), sum(len(f.points) for f in parts))
        self.assertEqual(m.fruitlet_id, max(parts, key=lambda f: len(f.points)).fruitlet_id)
        split = data.merge_split(rng, name, fr, extra, pb.merge_of, dict(split_p=1.0))
        self.assertEqual(len(split), len(fr) + 1)
        a, b = split[-2:]
        whole = next(f for f in fr if f.mask_id == a.mask_id[1])
        self.assertEqual(len(a.points) + len(b.points), len(whole.points))
        self.assertEqual(sorted([a.fruitlet_id is None, b.fruitlet_id is None]), [False, True])

    def test_matcher_training_resumes_after_a_kill(self):
        """A run killed right after an epoch's save and then given again ends as an uninterrupted
        run ends (same steps, same weights), counting two runs; its resume files are gone."""
        kw = dict(ablation="no-pretrain", epochs=3, minutes=1e4, batch=4, variants=2, seed=5,
                  log=lambda *a: None, threads=1, gap_power=1.0, aug=dict(data.MATCHER_AUG, growth=0.3),
                  cfg_overrides=dict(dropout=0.0, d_model=64, n_heads=4, n_layers=2))
        ref = TR.train(self.root, os.path.join(self.dir, "ref.pt"), **kw)
        out = os.path.join(self.dir, "killed.pt")
        real = TR.resume.save

        def save_then_die(o, st):
            real(o, st)
            raise KeyboardInterrupt

        TR.resume.save = save_then_die
        try:
            with self.assertRaises(KeyboardInterrupt):
                TR.train(self.root, out, **kw)
        finally:
            TR.resume.save = real
        self.assertTrue(os.path.exists(out + ".resume"))
        got = TR.train(self.root, out, **kw)
        self.assertEqual((got["steps"], got["epochs_run"], got["runs"]), (ref["steps"], ref["epochs_run"], 2))
        for k, v in ref["state_dict"].items():
            torch.testing.assert_close(got["state_dict"][k], v, msg=k)
        again = TR.train(self.root, out, **kw)  # the state stays: a finished run given again trains no
        self.assertEqual((again["steps"], again["runs"]), (ref["steps"], 2))  # more, and is no run of its own
        torch.testing.assert_close(again["state_dict"], got["state_dict"])
        with self.assertRaises(SystemExit):  # other settings: refused, not mixed into this run
            TR.resume.save(out, {"settings": {"seed": 6}})
            TR.train(self.root, out, **kw)
        os.remove(TR.resume.state_path(out))

    def test_init_keeps_the_weights_of_the_same_shape(self):
        """--init from a matcher of another positional input (image boxes -> 3-D boxes, as
        plants.py starts from the fruitlet matcher): every weight but the positional encoder's
        first layer comes from the init, and the card says which started fresh."""
        kw = dict(ablation="no-pretrain", epochs=1, minutes=1e4, batch=4, variants=2, seed=5,
                  log=lambda *a: None, threads=1)
        small = dict(dropout=0.0, d_model=64, n_heads=4, n_layers=2)
        src = os.path.join(self.dir, "init_src.pt")
        ref = TR.train(self.root, src, cfg_overrides=small, **kw)
        got = TR.train(self.root, os.path.join(self.dir, "init_box.pt"), init=src, lr=0.0,
                       cfg_overrides=dict(small, pos_mode="box"), **kw)
        self.assertEqual(got["init"]["fresh"], ["positional_encoder.fc1.weight"])
        self.assertEqual(tuple(got["state_dict"]["positional_encoder.fc1.weight"].shape[1:]), (24,))
        for k in ("layers.0.self_block.attn.q.weight", "match_assignment.1.final_proj.weight"):  # lr 0: as they were
            torch.testing.assert_close(got["state_dict"][k], ref["state_dict"][k], msg=k)
        same = TR.train(self.root, os.path.join(self.dir, "init_same.pt"), init=src, cfg_overrides=small, **kw)
        self.assertEqual(same["init"]["fresh"], [])

    def test_a_compact_export_fills_its_dropped_heads(self):
        """An exported model keeps only the last layer's match assignment (export drops the
        others): a fine-tune from it starts every dropped head as a copy of the last one."""
        net = M.FruitletMatcher(dict(M.DEFAULT_CONFIG, d_model=64, n_heads=4, n_layers=3))
        full = {k: v + 0.5 for k, v in net.state_dict().items()}
        compact = {k: v for k, v in full.items() if not k.startswith(("match_assignment.0.", "match_assignment.1."))}
        self.assertEqual(TR.fill_dropped_heads(compact, 3), [0, 1])
        self.assertEqual(sorted(compact), sorted(full))
        for k in full:
            if k.startswith("match_assignment.0."):
                torch.testing.assert_close(compact[k], full["match_assignment.2." + k[len("match_assignment.0."):]])
        self.assertEqual(TR.fill_dropped_heads(dict(full), 3), [])

    def test_matcher_train_export_reload(self):
        torch.manual_seed(0)
        caps, pairs = data.load_dataset(self.root)
        tr = [p for p in pairs if p["split"] == "train"][:6]
        # a narrower transformer than the shipped one keeps the test fast; names are the same
        cfg = dict(M.DEFAULT_CONFIG, dropout=0.0, d_model=64, n_heads=4, n_layers=2)
        net = M.FruitletMatcher(cfg)
        rng = np.random.default_rng(0)
        cache, half = TR.build_shape_cache(net, caps, tr, 2, rng, lambda *a: None)
        pb = data.PairBatcher(caps, tr, cfg["max_tokens"], cfg["pos_mode"])
        samples = [pb.sample(rng, p, True) for p in tr[:6]]
        b = E.collate(samples, cfg, lambda k, flip: cache[k][1 if flip else 0])
        self.assertEqual(tuple(b["shape"].shape), (len(samples), 2, 12, 256))
        params = [p for n, p in net.named_parameters() if not n.startswith("shape_encoder.")]
        opt = torch.optim.Adam(params, lr=1e-3)
        net.train()
        losses = []
        for _ in range(20):
            loss = M.match_loss(net(b["shape"], b["corners"], b["counts"]), b["m0"], b["m1"])
            opt.zero_grad()
            loss.backward()
            opt.step()
            losses.append(float(loss))
        self.assertLess(losses[-1], losses[0] * 0.8, losses)

        # checkpoint -> export -> reload
        ck = {"config": cfg, "state_dict": net.state_dict(), "threshold": 0.2,
              "val_metrics": {"mean": {"precision": 0.5, "recall": 0.5, "f1": 0.5}}, "data": self.root}
        ckp = os.path.join(self.dir, "m.pt")
        torch.save(ck, ckp)
        dec = M.ShapeDecoder()
        pre = os.path.join(self.dir, "pre.pt")
        torch.save({"state_dict": {"shape_decoder." + k: v for k, v in dec.state_dict().items()}}, pre)
        out = os.path.join(self.dir, "model.safetensors")
        _, gpath, card = X.export(ckp, out, pre, self.root, golden_pairs=1)
        tensors, meta = safetensors_io.load(out)
        sd = net.state_dict()
        self.assertEqual(set(tensors) - {k for k in tensors if k.startswith("shape_decoder.")}, set(sd))
        for k, v in sd.items():
            self.assertEqual(tuple(tensors[k].shape), tuple(v.shape), k)
            self.assertTrue(torch.equal(tensors[k], v.float()), k)
        card2 = json.loads(meta["model_card"])
        self.assertEqual(card2["threshold"], 0.2)
        self.assertEqual(card2["config"]["d_model"], 64)
        net2, cfg2, _ = E.load_exported(out)
        g, gmeta = safetensors_io.load(gpath)
        self.assertEqual(json.loads(gmeta["pairs"])[0]["a"].split("_")[0][0], "c")
        # the reloaded model reproduces the golden outputs from the golden inputs
        with torch.no_grad():
            n = int(g["point_counts"].shape[0])
            clouds = [c.astype(np.float64) for c in X.golden_clouds({k: v.numpy() for k, v in g.items()})]
            d2, _ = net2.shape_encoder(M.voxelize(clouds), n)
            self.assertLess((d2 - g["shape_descriptors"]).abs().max().item(), 1e-4)
            G = g["counts"].shape[0]
            shp = torch.zeros(G, 2, 12, 256)
            cor = torch.zeros(G, 2, 12, 12)
            for f, (gi, side, t) in enumerate(g["token_index"].long().tolist()):
                shp[gi, side, t] = g["shape_descriptors"][f]
                cor[gi, side, t] = g["corners"][f]
            P = net2(shp, cor, g["counts"].long(), all_layers=False)[-1]
        self.assertLess((P - g["log_assignment"]).abs().max().item(), 1e-4)
        self.assertIn("voxels", g)                               # the full golden of --no-compact

        # the compact form: two models with this encoder share one F16 encoder file; a third
        # keeps its own; every file reloads with the rounded values and a slim golden
        cdir = os.path.join(self.dir, "compact")
        os.makedirs(cdir)
        for name in ("a", "b"):
            X.export(ckp, os.path.join(cdir, name + ".safetensors"), pre, self.root, golden_pairs=1)
        other = dict(ck, state_dict={k: (v + 0.01 if k.startswith("shape_encoder.") else v)
                                     for k, v in net.state_dict().items()})
        torch.save(other, os.path.join(self.dir, "o.pt"))
        X.export(os.path.join(self.dir, "o.pt"), os.path.join(cdir, "o.safetensors"))
        import shrink_models
        plan = shrink_models.shrink(cdir, log=lambda s: None)
        self.assertEqual({n: p["choice"] for n, p in plan.items()}, {"a.safetensors": "all", "b.safetensors": "all",
                                                                      "o.safetensors": "all"})
        enc = os.path.join(cdir, shrink_models.SHARED)
        et, emeta, edt = safetensors_io.load(enc, with_dtypes=True)
        self.assertEqual(set(edt.values()), {"F16"})
        for name in ("a", "b", "o"):
            path = os.path.join(cdir, name + ".safetensors")
            raw, meta, dts = safetensors_io.load(path, with_dtypes=True)
            shared = name != "o"
            self.assertEqual(meta.get("shape_encoder_file"), shrink_models.SHARED if shared else None)
            self.assertEqual(any(k.startswith("shape_encoder.") for k in raw), not shared)
            self.assertFalse(any(k.startswith("shape_decoder.") or k.startswith("match_assignment.0.") for k in raw))
            self.assertEqual(set(dts.values()), {"F16"})
            full, _ = safetensors_io.load_model(path)
            src = other["state_dict"] if name == "o" else sd
            for k, v in full.items():
                self.assertTrue(torch.equal(v, v.half().float()), k)
                self.assertLess((v - src[k].float()).abs().max().item(), 1e-3 * max(1.0, src[k].abs().max().item()), k)
            card = json.loads(meta["model_card"])
            self.assertEqual(card["storage"]["dtype"], "F16")
            self.assertTrue(card["storage"]["parity_vs_f32"]["matches_identical"])
            if shared:
                gg, _ = safetensors_io.load(X.golden_path(path))
                self.assertNotIn("voxels", gg)
                self.assertEqual(tuple(gg["points"].shape), (int(gg["point_counts"].sum()), 3))
                net3, _, _ = E.load_exported(path)
                with torch.no_grad():
                    pc = X.golden_pair_clouds({k: v.numpy() for k, v in gg.items()})
                    again = X.golden_tensors(net3, None, pc, net3.cfg, card["threshold"])
                self.assertTrue(np.array_equal(again["log_assignment"], gg["log_assignment"].numpy()))
        # idempotent: a second run writes the same bytes
        def files():
            out = {}
            for f in sorted(os.listdir(cdir)):
                with open(os.path.join(cdir, f), "rb") as fh:
                    out[f] = fh.read()
            return out
        before = files()
        shrink_models.shrink(cdir, log=lambda s: None)
        self.assertEqual(before, files())
        # int8 matrices with per-row scales: read back within half a step of the fp16 values,
        # recorded in the card, and left alone by shrink_models and by a second quantize run
        import quantize_models
        opath = os.path.join(cdir, "o.safetensors")
        f16, _ = safetensors_io.load_model(opath)
        quantize_models.quantize(cdir, ["o.safetensors"], min_numel=256, log=lambda s: None)
        q, qmeta, qdts = safetensors_io.load(opath, with_dtypes=True)
        i8 = sorted(k for k, v in qdts.items() if v == "I8")
        self.assertTrue(i8)
        self.assertFalse(any(k.endswith(".scale") for k in q))
        for k in i8:
            step = f16[k].reshape(f16[k].shape[0], -1).abs().max(dim=1).values / 127.0
            err = (q[k] - f16[k]).reshape(f16[k].shape[0], -1).abs().max(dim=1).values
            self.assertTrue(bool((err <= 0.5 * step + 1e-7).all()), k)
        qcard = json.loads(qmeta["model_card"])
        self.assertEqual(qcard["storage"]["i8_tensors"], i8)
        self.assertEqual(qcard["storage"]["int8_parity"][0]["matches_identical_share"], 1.0)
        before = files()
        shrink_models.shrink(cdir, log=lambda s: None)
        quantize_models.quantize(cdir, ["o.safetensors"], log=lambda s: None)
        self.assertEqual(before, files())
        # a model whose shared encoder is gone fails naming both files
        os.remove(enc)
        with self.assertRaisesRegex(ValueError, "a.safetensors.*pomona_shape_encoder.safetensors"):
            safetensors_io.load_model(os.path.join(cdir, "a.safetensors"))


class TrackPlantProtocolTest(unittest.TestCase):
    def test_folds_and_test_rotation(self):
        pairs = [{"a": "maize_c_plant%d_D0%d" % (k, d), "b": "maize_c_plant%d_D0%d" % (k, d + g), "day_gap": g,
                  "split": "train"} for k in (1, 2) for d in range(3) for g in (1, 2, 4)]
        self.assertEqual(TP.plant_of("maize_c_plant2_D01"), "maize_c_plant2")
        fp = TP.with_split(pairs, "maize_c_plant1", (1, 2, 3), 2)
        test = [p for p in fp if p["split"] == "test"]
        self.assertEqual(len(test), 3)                       # plant 1, gap 2 only
        self.assertTrue(all(TP.plant_of(p["a"]) == "maize_c_plant1" and p["day_gap"] == 2 for p in test))
        train = [p for p in fp if p["split"] == "train"]
        self.assertEqual(len(train), 6)                      # plant 2, gaps 1 and 2 (4 is out)
        self.assertFalse(any(TP.plant_of(p["a"]) == "maize_c_plant1" for p in train))
        rng = np.random.default_rng(0)
        pts = rng.normal(size=(50, 3))
        caps = {"s": data.Capture("s", [data.Fruitlet(1, pts, 7)], [1], {1: 7})}
        out = TP.rotated(caps, ["s"], rng, 20.0)
        q = out["s"].fruitlets[0].points
        self.assertTrue(np.allclose(q[:, 2], pts[:, 2]))     # about z: heights kept
        a = math.degrees(math.atan2(q[0, 1], q[0, 0]) - math.atan2(pts[0, 1], pts[0, 0]))
        a = (a + 180) % 360 - 180
        self.assertLessEqual(abs(a), 20.0 + 1e-9)
        self.assertTrue(np.allclose(np.linalg.norm(q[:, :2], axis=1), np.linalg.norm(pts[:, :2], axis=1)))
        self.assertIs(caps["s"].fruitlets[0].points, pts)    # the originals are untouched


class FruitletsRecipeTest(unittest.TestCase):
    def test_an_extracted_orchard_keeps_only_what_training_reads(self):
        import fruitlets as FR
        with tempfile.TemporaryDirectory() as d:
            cap = os.path.join(d, "c0000_2021-05-18_0")
            os.makedirs(cap)
            os.makedirs(os.path.join(d, "clouds"))
            for f in ("left.png", "right.png", "disparity.pfm", "gt_disparity.pfm", "labels.json", "capture.json"):
                open(os.path.join(cap, f), "w").close()
            open(os.path.join(d, "clouds", "c0000_2021-05-18_0.ply"), "w").close()
            open(os.path.join(d, "pairs.json"), "w").close()
            FR.drop_images(d)
            self.assertEqual(sorted(os.listdir(cap)), ["capture.json", "labels.json"])
            self.assertTrue(os.path.exists(os.path.join(d, "clouds", "c0000_2021-05-18_0.ply")))
            self.assertTrue(os.path.exists(os.path.join(d, "pairs.json")))


if __name__ == "__main__":
    unittest.main()
