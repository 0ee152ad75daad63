#!/usr/bin/python3
"""Tests of the learned upsamplers' training code (learned/upsampling/): primitives and losses
against brute force and hand computations, the networks' sizes against docs/learned_brief.md,
the training/evaluation split of the meshes, the patch data, and tiny training runs that lower
the validation loss, repeat bit for bit and export models the C++ adapter runs.
Usage: test_upsampling.py PCBENCH_BINARY REPO_ROOT (as ctest runs it)."""
import itertools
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


def rand(*shape, seed=0):
    import torch
    return torch.rand(*shape, generator=torch.Generator().manual_seed(seed))


def hungarian(cost):
    """Minimum-cost perfect assignment of a square cost matrix (list of lists): the classic
    O(n^3) potentials algorithm; returns the total cost."""
    n = len(cost)
    inf = float("inf")
    u, v, p, way = [0.0] * (n + 1), [0.0] * (n + 1), [0] * (n + 1), [0] * (n + 1)
    for i in range(1, n + 1):
        p[0], j0 = i, 0
        minv, used = [inf] * (n + 1), [False] * (n + 1)
        while True:
            used[j0] = True
            i0, delta, j1 = p[j0], inf, 0
            for j in range(1, n + 1):
                if not used[j]:
                    cur = cost[i0 - 1][j - 1] - u[i0] - v[j]
                    if cur < minv[j]:
                        minv[j], way[j] = cur, j0
                    if minv[j] < delta:
                        delta, j1 = minv[j], j
            for j in range(n + 1):
                if used[j]:
                    u[p[j]] += delta
                    v[j] -= delta
                else:
                    minv[j] -= delta
            j0 = j1
            if p[j0] == 0:
                break
        while True:
            j1 = way[j0]
            p[j0] = p[j1]
            j0 = j1
            if j0 == 0:
                break
    return sum(cost[p[j] - 1][j - 1] for j in range(1, n + 1))


class Prims(unittest.TestCase):
    def test_ball_query_against_brute_force(self):
        from learned.common.prims import ball_query
        ref, q = rand(2, 200, 3, seed=1), rand(2, 30, 3, seed=2)
        got = ball_query(q, ref, 0.15, 8)
        for b in range(2):
            for m in range(30):
                hits = [n for n in range(200)
                        if sum((x - y) ** 2 for x, y in zip(q[b, m].tolist(),
                                                            ref[b, n].tolist())) < 0.15 ** 2]
                want = (hits + [hits[0]] * 8)[:8] if hits else [0] * 8
                self.assertEqual(got[b, m].tolist(), want)

    def test_interpolate3_against_brute_force(self):
        from learned.common.prims import interpolate3
        xyz, ref, feat = rand(1, 20, 3, seed=3), rand(1, 9, 3, seed=4), rand(1, 9, 5, seed=5)
        got = interpolate3(xyz, ref, feat)
        for n in range(20):
            d2 = [sum((a - b) ** 2 for a, b in zip(xyz[0, n].tolist(), ref[0, m].tolist()))
                  for m in range(9)]
            near = sorted(range(9), key=lambda m: d2[m])[:3]
            w = [1 / max(d2[m], 1e-10) for m in near]
            for c in range(5):
                want = sum(wi * feat[0, m, c].item() for wi, m in zip(w, near)) / sum(w)
                self.assertAlmostEqual(got[0, n, c].item(), want, places=5)


class Losses(unittest.TestCase):
    def test_approximate_emd_against_the_exact_assignment(self):
        """The approxmatch plan moves all the mass (rows and columns sum to 1), so its cost is at
        least the optimal assignment's (Birkhoff). Against the exact assignment (hungarian(),
        itself checked against all 5040 permutations of 7-point sets), the stated gaps: at most
        8 % above it on 64-point sets matched up to N(0, 0.03) noise (the regime of training,
        measured 0-5 %), at most 35 % on independent random 64-point sets (measured 14-24 %) and
        on 7-point sets (4-14 %)."""
        import torch
        from learned.upsampling.losses import approx_match, emd
        gaps = {"7 random": [], "64 near": [], "64 random": []}
        for trial in range(4):
            g = torch.Generator().manual_seed(100 + trial)
            for kind, n in (("7 random", 7), ("64 near", 64), ("64 random", 64)):
                a = torch.rand(1, n, 3, generator=g)
                if kind == "64 near":
                    b = a[:, torch.randperm(n, generator=g)] + \
                        torch.randn(1, n, 3, generator=g) * 0.03
                else:
                    b = torch.rand(1, n, 3, generator=g)
                match = approx_match(a, b)[0]
                self.assertTrue(torch.allclose(match.sum(0), torch.ones(n), atol=1e-4))
                self.assertTrue(torch.allclose(match.sum(1), torch.ones(n), atol=1e-4))
                d = [[math.dist(a[0, i].tolist(), b[0, j].tolist()) for j in range(n)]
                     for i in range(n)]
                exact = hungarian(d) / n
                if n == 7:
                    brute = min(sum(d[i][p[i]] for i in range(7))
                                for p in itertools.permutations(range(7))) / 7
                    self.assertAlmostEqual(exact, brute, places=9)
                approx = emd(a, b).item()
                self.assertGreaterEqual(approx, exact - 1e-5)
                gaps[kind].append(approx / exact - 1)
        print("approximate EMD above the exact assignment: " + ", ".join(
            f"{k} {100 * min(v):.1f}-{100 * max(v):.1f} %" for k, v in gaps.items()))
        self.assertLess(max(gaps["64 near"]), 0.08)
        self.assertLess(max(gaps["64 random"]), 0.35)
        self.assertLess(max(gaps["7 random"]), 0.35)

    def test_emd_of_a_permuted_copy_is_about_zero_and_radius_divides(self):
        import torch
        from learned.upsampling.losses import emd
        a = rand(2, 64, 3, seed=7)
        b = a[:, torch.randperm(64, generator=torch.Generator().manual_seed(1))]
        self.assertLess(emd(a, b).item(), 1e-3)
        c = rand(2, 64, 3, seed=8)
        self.assertAlmostEqual(emd(a, c, torch.tensor([2.0, 2.0])).item(), emd(a, c).item() / 2,
                               places=5)

    def test_chamfer_by_hand(self):
        import torch
        from learned.upsampling.losses import chamfer
        p = torch.tensor([[[0.0, 0, 0], [1, 0, 0]]])
        q = torch.tensor([[[0.0, 0.1, 0], [3, 0, 0], [1, 0, 0.2]]])
        # p->q squared: 0.01, 0.04; q->p: 0.01, 4, 0.04
        want = 0.5 * (0.05 / 2) + 0.5 * (4.05 / 3)
        self.assertAlmostEqual(chamfer(p, q).item(), want, places=6)

    def test_repulsions_by_brute_force(self):
        from learned.upsampling.losses import repulsion_pugan, repulsion_punet
        x = rand(1, 12, 3, seed=9) * 0.2
        pts = x[0].tolist()
        near = []
        for i, p in enumerate(pts):
            d2 = sorted(sum((a - b) ** 2 for a, b in zip(p, q)) for j, q in enumerate(pts)
                        if j != i)
            near.append(d2[:4])
        pg = sum(max(0.0, 0.001 - d) for row in near for d in row) / 48
        pn = sum(0.07 - math.sqrt(d) * math.exp(-d / 0.03 ** 2) for row in near for d in row) / 48
        self.assertAlmostEqual(repulsion_pugan(x).item(), pg, places=6)
        self.assertAlmostEqual(repulsion_punet(x).item(), pn, places=6)

    def test_uniform_losses_rank_a_lattice_below_random_below_clusters(self):
        """On the unit disk (the patch of radius 1 both losses assume), a square lattice of about
        512 points scores lower than as many uniformly random points, which score lower than the
        same count in 8 tight clusters."""
        import torch
        from learned.upsampling.losses import uniform_loss, uniform_loss_paper
        s = math.sqrt(math.pi / 512)
        g = torch.arange(-1, 1 + 1e-9, s)
        lattice = torch.stack(torch.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
        lattice = lattice[lattice.norm(dim=1) <= 1]
        n = lattice.shape[0]
        gen = torch.Generator().manual_seed(3)
        r, t = torch.rand(n, generator=gen).sqrt(), torch.rand(n, generator=gen) * 2 * math.pi
        random = torch.stack([r * t.cos(), r * t.sin()], 1)
        centres = (torch.rand(8, 2, generator=gen) - 0.5) * 1.2
        clusters = centres[torch.arange(n) % 8] + torch.randn(n, 2, generator=gen) * 0.02
        flat = [torch.cat([c, torch.zeros(n, 1)], 1).unsqueeze(0)
                for c in (lattice, random, clusters)]
        for loss in (uniform_loss, uniform_loss_paper):
            values = [loss(c).item() for c in flat]
            print(f"{loss.__name__}: lattice {values[0]:.4g}, random {values[1]:.4g}, "
                  f"clusters {values[2]:.4g} ({n} points)")
            self.assertLess(values[0], values[1])
            self.assertLess(values[1], values[2])

    def test_uniform_loss_of_coincident_points_by_hand(self):
        """All points at one place: every ball holds n copies whose nearest-neighbour distance
        is 0 (sqrt(1e-8) after the guard), so each p contributes (1e-4 - d_hat)^2 / d_hat
        (100 p)^2 with d_hat = sqrt(pi p / n)."""
        import torch
        from learned.upsampling.losses import uniform_loss
        x = torch.zeros(1, 500, 3)
        want = 0.0
        for p in (0.004, 0.006, 0.008, 0.010, 0.012):
            n = max(2, int(500 * p))
            d_hat = math.sqrt(math.pi * p / n)
            want += (1e-4 - d_hat) ** 2 / (d_hat + 1e-8) * (100 * p) ** 2 / 5
        self.assertAlmostEqual(uniform_loss(x).item(), want, places=5)

    def test_lsgan_by_hand(self):
        import torch
        from learned.upsampling.losses import lsgan_d, lsgan_g
        real, fake = torch.tensor([0.5, 1.5]), torch.tensor([0.2, -0.4])
        self.assertAlmostEqual(lsgan_d(real, fake).item(), 0.25 + 0.1, places=6)
        self.assertAlmostEqual(lsgan_d(real, fake, half=True).item(), 0.175, places=6)
        self.assertAlmostEqual(lsgan_g(fake).item(), (0.64 + 1.96) / 2, places=6)


class Networks(unittest.TestCase):
    def test_sizes_match_the_brief_and_modules_script(self):
        import torch
        from learned.upsampling.models import GPUGANDiscriminator, PUGANDiscriminator, \
            PUGANGenerator, PUNet, parameter_count
        # docs/learned_brief.md: PU-Net 814,307; PU-GAN G 541,601 at its paper size (256
        # points, r' = 6); D 142,594; GPU-GAN D (reconstruction) 96,769.
        self.assertEqual(parameter_count(PUNet()), 814307)
        self.assertEqual(parameter_count(PUGANGenerator(256, 6)), 541601)
        self.assertEqual(parameter_count(PUGANDiscriminator()), 142594)
        self.assertEqual(parameter_count(GPUGANDiscriminator()), 96769)
        for g in (PUNet(), PUGANGenerator()):
            s = torch.jit.script(g.eval())
            for p in (128, 40):  # the trained size and a smaller patch
                x = rand(3, p, 3, seed=p) * 2 - 1
                y = s(x)
                self.assertEqual(list(y.shape), [3, 4 * p, 3])
                self.assertTrue(torch.isfinite(y).all())
                self.assertTrue(torch.allclose(y, g(x), atol=1e-5))
        for d in (PUGANDiscriminator(), GPUGANDiscriminator()):
            self.assertEqual(list(torch.jit.script(d)(rand(2, 512, 3)).shape), [2])


class Split(unittest.TestCase):
    def test_no_training_or_validation_mesh_is_used_by_an_experiment(self):
        from learned.upsampling import data
        used = data.used_meshes(PCBENCH, ROOT)
        for m in ("blade", "turbine", "camel", "cow", "elephant", "fandisk", "bunny00",
                  "armadillo", "eight"):
            self.assertIn(m, used)  # the check sees the evaluated meshes
        self.assertFalse(set(data.TRAIN_MESHES) & used)
        self.assertFalse(set(data.VALIDATION_MESHES) & used)
        self.assertFalse(set(data.TRAIN_MESHES) & set(data.VALIDATION_MESHES))

    def test_the_check_sees_a_mesh_a_new_manifest_names(self):
        from learned.upsampling import data
        with tempfile.TemporaryDirectory() as root:
            os.makedirs(os.path.join(root, "experiments", "ci"))
            with open(os.path.join(root, "experiments", "ci", "x.json"), "w") as f:
                json.dump({"dataset": {"params": {"shapes": "cow, " + data.TRAIN_MESHES[3]}}}, f)
            self.assertIn(data.TRAIN_MESHES[3], data.used_meshes(PCBENCH, root))


class Data(unittest.TestCase):
    def test_patches_are_the_nearest_points_by_distance_and_batches_are_normalised(self):
        import torch
        from learned.upsampling import data
        pts = rand(3000, 3, seed=11)
        patches = data.cut_patches(pts, 3)
        self.assertEqual(list(patches.shape), [3, 1024, 3])
        for k in range(3):
            seed = patches[k, 0]
            d = (patches[k] - seed).norm(dim=1)
            self.assertEqual(d[0].item(), 0.0)
            self.assertTrue((d[1:] >= d[:-1] - 1e-6).all())
            far = (pts - seed).norm(dim=1).sort()[0][1023]
            self.assertLessEqual(d.max().item(), far.item() + 1e-6)
        gen = torch.Generator().manual_seed(2)
        idx = data.nonuniform_indices(512, 128, gen)
        self.assertEqual(len(set(idx.tolist())), 128)
        self.assertTrue(((idx >= 0) & (idx < 512)).all())
        x, gt, radius = data.make_batch(patches, [0, 2], 128, 4, gen, augment=False)
        self.assertEqual(list(x.shape), [2, 128, 3])
        self.assertEqual(list(gt.shape), [2, 512, 3])
        self.assertTrue(torch.allclose(gt.mean(1), torch.zeros(2, 3), atol=1e-5))
        self.assertTrue(torch.allclose(gt.norm(dim=2).max(1)[0], torch.ones(2), atol=1e-5))
        self.assertEqual(radius.tolist(), [1.0, 1.0])
        for b in range(2):  # every input point is a ground-truth point
            d = ((x[b].unsqueeze(1) - gt[b].unsqueeze(0)) ** 2).sum(-1).min(1)[0]
            self.assertLess(d.max().item(), 1e-10)


class TinyTraining(unittest.TestCase):
    def train(self, name, folder, extra=()):
        cmd = ["/usr/bin/python3", os.path.join(ROOT, "learned", name, "train.py"),
               "--pcbench", PCBENCH, "--data", os.path.join(self.tmp, "data"),
               "--out", os.path.join(folder, "model"), "--work", os.path.join(folder, "work"),
               "--samples", "1", "--patches", "6", "--val-patches", "16", "--batch", "4",
               "--iters", "8", "--val-every", "8", "--minutes", "0", *extra]
        r = subprocess.run(cmd, capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stdout[-2000:] + r.stderr[-3000:])
        with open(os.path.join(folder, "model", "history.json")) as f:
            return json.load(f)

    def apply(self, model):
        """Runs the exported model through pcbench (torchscript_upsampler) on 300 points."""
        cloud = os.path.join(self.tmp, "in.ply")
        x = rand(300, 3, seed=4)
        with open(cloud, "w") as f:
            f.write("ply\nformat ascii 1.0\nelement vertex 300\nproperty float x\n"
                    "property float y\nproperty float z\nend_header\n")
            f.writelines(f"{a} {b} {c}\n" for a, b, c in x.tolist())
        out = os.path.join(self.tmp, "out.ply")
        r = subprocess.run([PCBENCH, "apply", "torchscript_upsampler", cloud, out, "-p",
                            f"model={model}"], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("300 -> 1200 points", r.stdout + r.stderr)

    def test_pu_net_lowers_the_loss_repeats_and_exports(self):
        with tempfile.TemporaryDirectory() as self.tmp:
            a = self.train("pu_net", os.path.join(self.tmp, "a"))
            b = self.train("pu_net", os.path.join(self.tmp, "b"))
            self.assertLess(a["val"][-1]["emd"], a["val"][0]["emd"])
            self.assertEqual([h["loss"] for h in a["train"]], [h["loss"] for h in b["train"]])
            self.apply(os.path.join(self.tmp, "a", "model", "pu_net.pt"))
            self.assertTrue(os.path.exists(os.path.join(self.tmp, "a", "model", "README.md")))

    def test_gpu_gan_runs_both_phases_and_exports(self):
        with tempfile.TemporaryDirectory() as self.tmp:
            h = self.train("gpu_gan", os.path.join(self.tmp, "g"),
                           ["--pretrain-minutes", "0", "--pretrain-work",
                            os.path.join(self.tmp, "phase_a")])
            phases = [v["phase"] for v in h["val"]]
            self.assertEqual(phases[0], "A")
            self.assertEqual(phases[-1], "B")
            self.assertLess(h["val"][-1]["emd"], h["val"][0]["emd"])
            self.assertTrue(all("adv" in t for t in h["train"] if t["phase"] == "B"))
            self.apply(os.path.join(self.tmp, "g", "model", "gpu_gan.pt"))


if __name__ == "__main__":
    PCBENCH, ROOT = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    sys.path.insert(0, ROOT)
    del sys.argv[1:3]
    unittest.main(verbosity=2)
