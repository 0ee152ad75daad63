#!/usr/bin/python3
"""Tests of the USIP training code (learned/): primitives against brute force, losses against
hand computations, features against the C++ normals kernel, the training/evaluation split, and a
tiny training run that lowers the validation loss and exports a model that loads.
Usage: test_usip.py PCBENCH_BINARY REPO_ROOT (as ctest runs it)."""
import glob
import json
import math
import os
import subprocess
import sys
import tempfile
import unittest

PCBENCH = ROOT = None


def setUpModule():
    try:
        import torch  # noqa: F401
    except ImportError:
        raise RuntimeError("python3-torch is missing: run scripts/setup")


class Prims(unittest.TestCase):
    def test_knn_and_nearest_against_brute_force(self):
        import torch
        from learned.common.prims import knn, nearest
        g = torch.Generator().manual_seed(3)
        ref = torch.rand(2, 300, 3, generator=g) * 10
        q = torch.rand(2, 40, 3, generator=g) * 10
        idx = knn(q, ref, 5)
        d, j = nearest(q, ref)
        for b in range(2):
            for m in range(40):
                dist = [math.dist(q[b, m].tolist(), ref[b, n].tolist()) for n in range(300)]
                order = sorted(range(300), key=lambda n: dist[n])
                self.assertEqual(idx[b, m].tolist(), order[:5])
                self.assertEqual(int(j[b, m]), order[0])
                self.assertAlmostEqual(float(d[b, m]), dist[order[0]], places=4)

    def test_fps_against_a_naive_loop(self):
        import torch
        from learned.common.prims import farthest_point_sample
        g = torch.Generator().manual_seed(4)
        x = torch.rand(1, 200, 3, generator=g)
        got = farthest_point_sample(x, 20, 7)[0].tolist()
        pts = x[0].tolist()
        chosen, mind = [7], [float("inf")] * 200
        for _ in range(19):
            last = pts[chosen[-1]]
            mind = [min(mind[i], sum((a - b) ** 2 for a, b in zip(pts[i], last)))
                    for i in range(200)]
            chosen.append(max(range(200), key=lambda i: (mind[i], -i)))
        self.assertEqual(got, chosen)


class Losses(unittest.TestCase):
    def test_probabilistic_chamfer_by_hand(self):
        import torch
        from learned.usip.losses import probabilistic_chamfer
        src = torch.tensor([[[0.0, 0, 0], [1, 0, 0]]])
        dst = torch.tensor([[[0.0, 0, 1], [3, 0, 0]]])
        s_src = torch.tensor([[1.0, 2.0]])
        s_dst = torch.tensor([[0.5, 1.0]])
        # src0 -> dst0: d 1, s (1 + 0.5)/2 = 0.75: ln 0.75 + 1/0.75 = 1.045651
        # src1 -> dst0: d sqrt(2), s (2 + 0.5)/2 = 1.25: ln 1.25 + 1.414214/1.25 = 1.354515
        # dst0 -> src0: d 1, s 0.75: 1.045651
        # dst1 -> src1: d 2, s (1 + 2)/2 = 1.5: ln 1.5 + 2/1.5 = 1.738798
        want = (1.045651 + 1.354515) / 2 + (1.045651 + 1.738798) / 2
        self.assertAlmostEqual(float(probabilistic_chamfer(src, s_src, dst, s_dst)), want, 5)

    def test_point_to_point_by_hand(self):
        import torch
        from learned.usip.losses import point_to_point
        kp = torch.tensor([[[0.0, 0, 0.5], [2, 0, 0]]])
        pts = torch.tensor([[[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]])
        self.assertAlmostEqual(float(point_to_point(kp, pts)), (0.5 + 1.0) / 2, 6)


class DescriptorLosses(unittest.TestCase):
    def test_saliency_weights_by_hand(self):
        import torch
        from learned.usip_desc.losses import saliency_weights
        # ŵ = [1 - σ]_+ = 0.8, 0.5, 0 (σ 1.5 is above ξ); w = 3 ŵ / 1.3
        w = saliency_weights(torch.tensor([[0.2, 0.5, 1.5]]), 1.0)
        for got, want in zip(w[0].tolist(), [3 * 0.8 / 1.3, 3 * 0.5 / 1.3, 0.0]):
            self.assertAlmostEqual(got, want, 6)
        self.assertEqual(saliency_weights(torch.tensor([[2.0, 3.0]]), 1.0).tolist(), [[0, 0]])

    def test_weighted_triplet_by_hand(self):
        import torch
        from learned.usip_desc.losses import weighted_triplet
        f = torch.tensor([[[1.0, 0.0], [0.0, 1.0]]])
        g = torch.tensor([[[0.6, 0.8], [1.0, 0.0], [0.0, -1.0]]])
        pos, neg = torch.tensor([[1, 0]]), torch.tensor([[0, 2]])
        valid = torch.tensor([[True, True]])
        w = torch.tensor([[2.0, 0.5]])
        # anchor 0: |f0 - g1| = 0, |f0 - g0| = sqrt(0.16 + 0.64) = 0.894427: [0 - 0.894427 +
        # 0.2]_+ = 0; anchor 1: |f1 - g0| = sqrt(0.36 + 0.04) = 0.632456, |f1 - g2| = 2:
        # [0.632456 - 2 + 0.2]_+ = 0 -> with margin 1.5: anchor 0 0.605573 (w 2), anchor 1
        # 0.132456 (w 0.5): (2 * 0.605573 + 0.5 * 0.132456) / 2 valid anchors
        self.assertAlmostEqual(float(weighted_triplet(f, g, pos, neg, valid, w, 0.2)), 0.0, 6)
        self.assertAlmostEqual(float(weighted_triplet(f, g, pos, neg, valid, w, 1.5)),
                               (2 * 0.605573 + 0.5 * 0.132456) / 2, 5)
        valid = torch.tensor([[True, False]])
        self.assertAlmostEqual(float(weighted_triplet(f, g, pos, neg, valid, w, 1.5)),
                               2 * 0.605573, 5)

    def test_pick_pairs(self):
        import torch
        from learned.usip_desc.losses import pick_pairs
        a = torch.tensor([[[0.0, 0, 0], [10.0, 0, 0]]])
        b = torch.tensor([[[0.1, 0, 0], [1.0, 0, 0], [5.0, 0, 0]]])
        for seed in range(10):
            pos, neg, valid = pick_pairs(a, b, 0.5, torch.Generator().manual_seed(seed))
            self.assertEqual(int(pos[0, 0]), 0)  # 0.1 m away
            self.assertIn(int(neg[0, 0]), (1, 2))  # farther than 0.5 m
            self.assertEqual(valid[0].tolist(), [True, False])  # anchor 1: nothing within 0.5
        hard = {int(pick_pairs(a, b, 0.5, torch.Generator().manual_seed(s))[1][0, 0])
                for s in range(40)}
        self.assertEqual(hard, {1, 2})  # both hard (nearest beyond rho, 1) and random picks


def export_street(work, scans=1, seed=9001):
    manifest = {"name": "t", "seed": 1, "datasets": [{"generator": "lidar_street", "params": {
        "scans": scans, "layout_seed": seed}}], "stages": {"detector": [{"method": "random"}]},
        "metrics": ["repeatability"]}
    path = os.path.join(work, "m.json")
    with open(path, "w") as f:
        json.dump(manifest, f)
    subprocess.run([PCBENCH, "dataset", path, "--export", os.path.join(work, "x")], check=True,
                   stdout=subprocess.DEVNULL)
    scan = os.path.join(work, "x", "0_lidar_street", "scan_000.ply")
    vox = os.path.join(work, "v.ply")
    subprocess.run([PCBENCH, "apply", "voxel_grid", scan, vox, "-p", "leaf_m=0.3"], check=True,
                   stdout=subprocess.DEVNULL)
    return vox


class Features(unittest.TestCase):
    def test_plane_and_isolated_point(self):
        import torch
        from learned.common.features import normals_curvature
        xs = torch.arange(-5, 6, dtype=torch.float32) * 0.1
        grid = torch.stack(torch.meshgrid(xs, xs, indexing="ij"), -1).reshape(-1, 2)
        pts = torch.cat([grid, torch.full((grid.shape[0], 1), -1.0)], 1)
        pts = torch.cat([pts, torch.tensor([[10.0, 10.0, 10.0]])])
        f = normals_curvature(pts, 0.25)
        # the plane z = -1 seen from the origin: normal +z, curvature 0
        self.assertTrue(torch.allclose(f[:-1, :3], torch.tensor([0.0, 0, 1]).expand(121, 3),
                                       atol=1e-6))
        self.assertLess(float(f[:-1, 3].abs().max()), 1e-6)
        self.assertEqual(f[-1].tolist(), [0.0, 0.0, 0.0, 0.0])  # fewer than 3 neighbours

    def test_normals_match_the_cpp_kernel_on_a_street_scan(self):
        import numpy as np
        import torch
        from learned.common.features import normals_curvature, radius_pairs
        from learned.common.ply import read_ply_props, read_ply_xyz
        with tempfile.TemporaryDirectory() as work:
            vox = export_street(work)
            out = os.path.join(work, "n.ply")
            subprocess.run([PCBENCH, "apply", "normals", vox, out, "-p", "radius_m=0.9", "-p",
                            "undefined=keep"], check=True, stdout=subprocess.DEVNULL)
            pts = read_ply_xyz(vox)
            cpp = read_ply_props(out, ["nx", "ny", "nz"])
            self.assertTrue(np.array_equal(read_ply_xyz(out), pts))
        ours = normals_curvature(torch.from_numpy(pts), 0.9)[:, :3].numpy()
        undefined = np.isnan(cpp).any(1)
        self.assertGreater(undefined.sum(), 0)  # the scan has isolated points
        self.assertTrue((np.abs(ours[undefined]).sum(1) == 0).all())
        angle = np.arccos(np.clip((ours * cpp).sum(1), -1, 1))
        # The kernel's covariance is float: fits of a few nearly collinear points (lidar rings
        # on the road) are ill-conditioned there and may tilt or flip their normal; with ten or
        # more neighbours the two agree to float rounding.
        i, _ = radius_pairs(torch.from_numpy(pts), 0.9)
        many = (~undefined) & (np.bincount(i.numpy(), minlength=len(pts)) >= 10)
        self.assertGreater(many.sum(), len(pts) // 2)
        self.assertGreaterEqual((angle[many] < 1e-3).mean(), 0.999)
        self.assertLess(angle[many].max(), 1e-2)
        self.assertGreaterEqual((angle[~undefined] < 1e-3).mean(), 0.995)


def lidar_street_seeds(manifest, generators=("lidar_street", "room_scan")):
    """The layout seeds of a manifest's lidar_street and room_scan datasets (default 1)."""
    with open(manifest) as f:
        m = json.load(f)
    entries = m.get("datasets", []) + ([m["dataset"]] if "dataset" in m else [])
    return [d.get("params", {}).get("layout_seed", 1) for d in entries
            if d.get("generator") in generators]


class Split(unittest.TestCase):
    def test_no_experiment_evaluates_on_a_training_street(self):
        from learned.usip import data
        manifests = glob.glob(os.path.join(ROOT, "experiments", "**", "*.json"), recursive=True)
        self.assertGreater(len(manifests), 10)
        for s in data.TRAIN_SEEDS + data.VALIDATION_SEEDS:
            self.assertIn(s, data.RESERVED_SEEDS)
        for path in manifests:
            for seed in lidar_street_seeds(path):
                self.assertNotIn(seed, data.RESERVED_SEEDS, f"{path} evaluates on a "
                                 f"lidar_street layout seed reserved for training ({seed})")

    def test_training_rooms_hold_training_meshes_only(self):
        from learned.upsampling.data import TRAIN_MESHES
        from learned.usip import data
        for seed in data.TRAIN_SEEDS + data.VALIDATION_SEEDS:
            meshes = data.room_objects(seed).split(",")
            self.assertEqual(len(meshes), 4)
            self.assertTrue(set(meshes) <= set(TRAIN_MESHES), meshes)

    def test_the_object_kind_refuses_an_evaluated_mesh(self):
        import argparse
        from learned.common import trainer
        args = argparse.Namespace(kind="objects", train_seeds="bunny00,anchor", val_seeds="",
                                  pcbench=PCBENCH)
        with self.assertRaises(SystemExit) as e:
            trainer.data_groups(args)
        self.assertIn("bunny00", str(e.exception))
        args.train_seeds = ""
        train, val = trainer.data_groups(args)
        self.assertGreater(len(train), 20)
        self.assertFalse(set(train) & set(val))

    def test_the_check_sees_a_reserved_seed(self):
        from learned.usip import data
        with tempfile.NamedTemporaryFile("w", suffix=".json") as f:
            json.dump({"datasets": [{"generator": "lidar_street", "params": {
                "layout_seed": data.TRAIN_SEEDS[2]}}]}, f)
            f.flush()
            self.assertIn(lidar_street_seeds(f.name)[0], data.RESERVED_SEEDS)


class Training(unittest.TestCase):
    def test_tiny_room_and_object_runs_lower_the_loss(self):
        """The room and object kinds (room_scan of reserved layouts, object_pairs samples of
        training meshes): a tiny run lowers the validation loss and exports the kind's
        preprocessing (its N and feature radius) and length scale."""
        import torch
        for kind, groups, val, n in (("room", "9001", "9009", 2048),
                                     ("objects", "3torus,anchor", "handle", 1024)):
            with self.subTest(kind=kind), tempfile.TemporaryDirectory() as work:
                out = os.path.join(work, "model")
                r = subprocess.run(
                    [sys.executable, os.path.join(ROOT, "learned", "usip", "train.py"),
                     "--pcbench", PCBENCH, "--kind", kind, "--work", work, "--out", out,
                     "--scans", "2", "--val-scans", "1", "--train-seeds", groups, "--val-seeds",
                     val, "--points", str(n), "--nodes", "32", "--iters", "40", "--val-every",
                     "40", "--val-pairs", "8", "--threads", "1"],
                    capture_output=True, text=True,
                    env=dict(os.environ, OMP_WAIT_POLICY="PASSIVE"))
                self.assertEqual(r.returncode, 0, r.stdout[-2000:] + r.stderr[-2000:])
                with open(os.path.join(out, "history.json")) as f:
                    h = json.load(f)
                self.assertLess(h["val"][-1]["loss"], h["val"][0]["loss"])
                extra = {"pcbench.json": ""}
                torch.jit.load(os.path.join(out, "usip.pt"), _extra_files=extra)
                meta = json.loads(extra["pcbench.json"])
                want = {"room": (0.09, 0.1, "y"), "objects": (0.135, 0.15, "so3")}[kind]
                self.assertEqual((meta["preprocess"]["normal_radius_m"],
                                  meta["training"]["scale"], meta["training"]["rotation"]), want)
                self.assertEqual(meta["training"]["dataset"]["kind"], kind)
                with open(os.path.join(out, "README.md")) as f:
                    self.assertIn(f"({kind} kind)", f.read())

    def test_a_tiny_run_lowers_the_loss_and_exports_a_model(self):
        import torch
        with tempfile.TemporaryDirectory() as work:
            out = os.path.join(work, "model")
            r = subprocess.run(
                [sys.executable, os.path.join(ROOT, "learned", "usip", "train.py"), "--pcbench",
                 PCBENCH, "--work", work, "--out", out, "--scans", "2", "--val-scans", "1",
                 "--train-seeds", "9001", "--points", "1024", "--nodes", "32", "--iters", "40",
                 "--val-every", "40", "--val-pairs", "8", "--threads", "1"],
                capture_output=True, text=True, env=dict(os.environ, OMP_WAIT_POLICY="PASSIVE"))
            self.assertEqual(r.returncode, 0, r.stdout[-2000:] + r.stderr[-2000:])
            with open(os.path.join(out, "history.json")) as f:
                h = json.load(f)
            self.assertEqual([v["iter"] for v in h["val"]], [0, 40])
            self.assertLess(h["val"][-1]["loss"], h["val"][0]["loss"])
            for name in ("usip.pt", "README.md", "loss.png"):
                self.assertTrue(os.path.exists(os.path.join(out, name)), name)
            extra = {"pcbench.json": ""}
            m = torch.jit.load(os.path.join(out, "usip.pt"), _extra_files=extra)
            meta = json.loads(extra["pcbench.json"])
            self.assertEqual((meta["contract"], meta["kind"]), ("pcbench-learned/1", "detector"))
            self.assertEqual(meta["preprocess"]["points"], 1024)
            g = torch.Generator().manual_seed(0)
            kp, sigma = m(torch.rand(1, 1024, 3, generator=g), torch.rand(1, 1024, 4, generator=g),
                          torch.rand(1, 32, 3, generator=g))
            self.assertEqual([list(kp.shape), list(sigma.shape)], [[1, 32, 3], [1, 32]])
            self.assertTrue(bool((sigma > 1e-3).all()))
            # resumable: a rerun with the same settings continues and does no more iterations
            r = subprocess.run(r.args, capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr[-2000:])
            self.assertIn("resumed at iteration 40", r.stdout)
            # the descriptor on that detector's keypoints, and on random keypoints
            for keypoints in ("usip", "random"):
                dout = os.path.join(work, "desc_" + keypoints)
                r = subprocess.run(
                    [sys.executable, os.path.join(ROOT, "learned", "usip_desc", "train.py"),
                     "--pcbench", PCBENCH, "--keypoints", keypoints, "--detector",
                     os.path.join(out, "usip.pt"), "--work", work, "--out", dout, "--scans", "2",
                     "--val-scans", "2", "--train-seeds", "9001", "--kp", "32", "--iters", "30",
                     "--val-every", "30", "--val-pairs", "2", "--threads", "1"],
                    capture_output=True, text=True,
                    env=dict(os.environ, OMP_WAIT_POLICY="PASSIVE"))
                self.assertEqual(r.returncode, 0, r.stdout[-2000:] + r.stderr[-2000:])
                name = "usip_desc" if keypoints == "usip" else "usip_desc_rs"
                with open(os.path.join(dout, "history.json")) as f:
                    h = json.load(f)
                self.assertLess(sum(x["loss"] for x in h["train"][-10:]),
                                sum(x["loss"] for x in h["train"][:10]), keypoints)
                extra = {"pcbench.json": ""}
                d = torch.jit.load(os.path.join(dout, name + ".pt"), _extra_files=extra)
                meta = json.loads(extra["pcbench.json"])
                self.assertEqual((meta["kind"], meta["dim"]), ("descriptor", 32))
                desc = d(torch.rand(1, 500, 3, generator=g) * 5,
                         torch.rand(1, 500, 4, generator=g), torch.rand(1, 7, 3, generator=g))
                self.assertEqual(list(desc.shape), [1, 7, 32])
                self.assertTrue(torch.allclose(desc.norm(dim=-1), torch.ones(1, 7), atol=1e-5))


if __name__ == "__main__":
    PCBENCH, ROOT = sys.argv[1], os.path.abspath(sys.argv[2])
    sys.path.insert(0, ROOT)
    unittest.main(argv=sys.argv[:1], verbosity=2)
