"""Training and validation patches of the learned upsamplers, made by the harness itself
(docs/learned_brief.md §6, docs/training.md).

Meshes: CGAL catalogue meshes that no manifest under experiments/ names and no dataset
generator has in a default (TRAIN_MESHES, VALIDATION_MESHES; used_meshes() is the check, run by
the trainer before it trains and by tests/learned/test_upsampling.py). Each mesh gets the evaluation's own ground truth:
`upsample_shapes` with gt_points 8192 (the unit-sphere-normalised mesh, Yuksel's Poisson-disk
sample), exported by `pcbench dataset --export`, `samples` times with other seeds (other
Poisson-disk samples). Patches: `patches` FPS seeds per sample (first seed index 0), each patch
the 1024 nearest sample points of its seed, ordered by distance to it, so that a model with r P
ground-truth points takes the first r P (its r P-nearest patch) and the non-uniform input
sampling below (a Gaussian over the index) gives a radial density bias, as PU-GAN's. At 8192
points per shape a 512-point patch is 1/16 of the surface, as a 128-point patch of a 2048-point
evaluation input is.
"""
import hashlib
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import torch

from learned.common.cache import cached_build
from learned.common.ply import read_ply_xyz
from learned.common.prims import farthest_point_sample, knn

# Catalogue meshes no manifest under experiments/ names and no generator default holds.
TRAIN_MESHES = ["3torus", "ChineseDragon-10kv", "anchor", "bear", "blobby", "bones", "cactus",
                "couplingdown", "cross", "cylinder", "dino", "diplodocus",
                "double-torus-example", "dragknob", "femur", "head", "helmet", "homer",
                "joint", "knot1", "knot2", "lion", "man", "mech-holes-shark", "mushroom",
                "nefertiti", "oblong", "pinion", "rotor", "spool", "star",
                "triceratops", "tripod"]
VALIDATION_MESHES = ["handle", "mannequin-devil", "part"]
GT_POINTS = 8192
PATCH_SIZE = 1024


def _tokens(value, out):
    """Every comma-separated token of every string in a JSON value, into the set `out`."""
    if isinstance(value, str):
        out.update(t.strip() for t in value.split(","))
    elif isinstance(value, list):
        for v in value:
            _tokens(v, out)
    elif isinstance(value, dict):
        for v in value.values():
            _tokens(v, out)


def used_meshes(pcbench, root=None):
    """The names (and any other comma-separated words) that the manifests under experiments/ and
    the registry's string defaults (`pcbench list --format md`) hold: a
    superset of the meshes any experiment evaluates on, which no training or validation mesh may
    be in."""
    root = root or os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    used = set()
    for folder, _, files in os.walk(os.path.join(root, "experiments")):
        for f in files:
            if f.endswith(".json"):
                with open(os.path.join(folder, f)) as fh:
                    _tokens(json.load(fh), used)
    listing = subprocess.run([pcbench, "list", "--format", "md"], check=True,
                             capture_output=True, text=True).stdout
    for row in listing.splitlines():
        cells = row.split("|")
        if len(cells) > 4 and cells[2].strip() == "string":
            default = cells[3].strip().strip("`")
            if default.startswith('"'):
                _tokens(json.loads(default), used)
    return used


def export_samples(pcbench, meshes, samples, workdir, log):
    """{mesh: [float32 [8192,3] arrays]}: `samples` ground truths of each mesh (seeds 1..)."""
    out = {}
    for s in range(1, samples + 1):
        manifest = {
            "name": "upsampler_training_data",
            "description": "training patches of learned/upsampling (meshes no experiment uses)",
            "seed": s,
            "dataset": {"generator": "upsample_shapes", "label": "train",
                        "params": {"shapes": ",".join(meshes), "gt_points": GT_POINTS,
                                   "ratio": 4}},
            "stages": {"upsample": [{"method": "identity"}]},
            "metrics": ["chamfer_l2sq_sum"],
        }
        mpath = os.path.join(workdir, f"manifest{s}.json")
        with open(mpath, "w") as f:
            json.dump(manifest, f, indent=1)
        folder = os.path.join(workdir, f"export{s}")
        subprocess.run([pcbench, "dataset", mpath, "--export", folder], check=True,
                       stdout=subprocess.DEVNULL)
        (sub,) = [d for d in os.listdir(folder) if os.path.isdir(os.path.join(folder, d))]
        for m in meshes:
            out.setdefault(m, []).append(read_ply_xyz(os.path.join(folder, sub, m + ".gt.ply")))
        log(f"data: ground truth {s}/{samples} of {len(meshes)} meshes exported")
    return out


def cut_patches(points, patches):
    """[patches, 1024, 3] float32: the 1024 nearest points of each of `patches` FPS seeds of
    points [n,3], each ordered by distance to its seed."""
    x = points.unsqueeze(0)
    seeds = farthest_point_sample(x, patches, 0)[0]
    idx = knn(x[:, seeds], x, PATCH_SIZE)[0]
    return x[0][idx].contiguous()


def build(pcbench, meshes, samples, patches, log):
    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory(prefix="pcb-upsampling-data-") as work:
        clouds = export_samples(pcbench, meshes, samples, work, log)
    out, owner = [], []
    for m in meshes:
        for c in clouds[m]:
            out.append(cut_patches(torch.from_numpy(c), patches))
            owner += [m] * patches
    data = torch.cat(out, 0)
    info = {"generator": "upsample_shapes", "meshes": list(meshes), "gt_points": GT_POINTS,
            "samples_per_mesh": samples, "patches_per_sample": patches,
            "patch_size": PATCH_SIZE, "patches": int(data.shape[0]),
            "sha256": hashlib.sha256(data.numpy().tobytes()).hexdigest()}
    log(f"data: {data.shape[0]} patches of {len(meshes)} meshes")
    return {"patches": data, "mesh": owner, "info": info}


def load_or_build(cache, **kw):
    """The data of build(**kw), cached in `cache` (rebuilt when any setting differs; the binary's path is not a setting)."""
    return cached_build(cache, build, kw, ignore=("log", "pcbench"))


def nonuniform_indices(n, k, gen):
    """k distinct indices of 0..n-1 drawn as PU-GAN's non-uniform sampling: a centre
    loc ~ U(0.1, 0.9), then int(N(loc, 0.3) n) repeatedly, out-of-range draws rejected, until k
    distinct; returned sorted."""
    loc = float(torch.rand(1, generator=gen)) * 0.8 + 0.1
    chosen = set()
    while len(chosen) < k:
        draws = (torch.randn(4 * k, generator=gen) * 0.3 + loc) * n
        for a in draws.tolist():
            a = math.floor(a)
            if 0 <= a < n:
                chosen.add(a)
                if len(chosen) == k:
                    break
    return torch.tensor(sorted(chosen))


def rotation_z(angle):
    c, s = math.cos(angle), math.sin(angle)
    return torch.tensor([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def make_batch(patches, rows, p, r, gen, augment):
    """(input [B,p,3], gt [B,r p,3], radius [B]) of the patches `rows`: gt = the first r p points
    of each patch, input = p of them by nonuniform_indices, both normalised by the gt's centroid
    and farthest distance; with `augment` the same rotation about z (uniform angle) and scale
    U(0.8, 1.2) for both (radius = the scale: the losses divide by it), and Gaussian jitter
    sigma 0.01 clipped at 0.03 on the input."""
    ins, gts, radii = [], [], []
    for i in rows:
        gt = patches[i, :r * p]
        x = gt[nonuniform_indices(r * p, p, gen)]
        c = gt.mean(0)
        scale = (gt - c).norm(dim=1).max()
        gt, x = (gt - c) / scale, (x - c) / scale
        radius = 1.0
        if augment:
            rot = rotation_z(float(torch.rand(1, generator=gen)) * 2 * math.pi)
            s = float(torch.rand(1, generator=gen)) * 0.4 + 0.8
            gt, x = gt @ rot.T * s, x @ rot.T * s
            x = x + (torch.randn(x.shape, generator=gen) * 0.01).clamp(-0.03, 0.03)
            radius = s
        ins.append(x)
        gts.append(gt)
        radii.append(radius)
    return torch.stack(ins), torch.stack(gts), torch.tensor(radii)


if __name__ == "__main__":
    sys.exit("run learned/<model>/train.py (scripts/train pu_net)")
