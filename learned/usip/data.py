"""Training and validation data for the USIP detector, made by the harness itself.

Three dataset kinds (KINDS), as papers/002's figures: `street` scans come from `lidar_street`
streets and `room` views from `room_scan` rooms whose layout seeds are reserved for training (see
TRAIN_SEEDS / VALIDATION_SEEDS below and docs/training.md: no manifest under experiments/ may
evaluate on them; tests/learned/test_usip.py checks it); `objects` are `object_pairs` samples of
the CGAL catalogue meshes of the upsamplers' training split (learned/upsampling/data.py
TRAIN_MESHES / VALIDATION_MESHES: meshes no manifest evaluates on). `pcbench dataset --export`
writes the clouds, `pcbench apply voxel_grid` thins each to the grid the evaluation manifests
apply before their detectors (streets 0.3 m, rooms 0.03 m, objects none), and each scan gets the per-point features the C++ adapter computes on its
input cloud (learned/common/features.py); training then draws random N-point subsets of them, as
the adapter does, so training sees what inference sees.
"""
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time

import torch

from learned.common.cache import cached_build

from learned.common.features import normals_curvature
from learned.common.ply import read_ply_xyz

# Layout seeds 9000-9999 of lidar_street are reserved for training learned models.
RESERVED_SEEDS = range(9000, 10000)
TRAIN_SEEDS = list(range(9001, 9009))   # 8 streets
VALIDATION_SEEDS = [9009]               # 1 street, never trained on


def subset_indices(n, points, gen):
    """The adapter's rule (methods/learned/learned_input.hpp sample_model_points): `points`
    distinct random indices when the cloud has more, else every index (the trainers batch
    clouds of exactly `points` points, so their scans must have at least that many)."""
    if n > points:
        return torch.randperm(n, generator=gen)[:points]
    return torch.arange(n)


# What each kind's training clouds are. A group is a layout seed (street, room) or a mesh
# (objects); `scans` clouds are made per group.
KINDS = {
    "street": "`lidar_street` scans (64 beams, 2 cm range noise, random heading)",
    "room": "`room_scan` views (Kinect-like, 320x240, 4 deg apart) of rooms furnished with "
            "training-split catalogue meshes",
    "objects": "`object_pairs` samples (8192 uniform surface points with normals in the unit "
               "sphere) of the training-split catalogue meshes",
}


def room_objects(seed):
    """The four catalogue meshes of a training room: training-split meshes only (the evaluation
    rooms hold room_scan's default objects)."""
    from learned.upsampling.data import TRAIN_MESHES
    return ",".join(TRAIN_MESHES[(4 * seed + j) % len(TRAIN_MESHES)] for j in range(4))


def dataset_entry(kind, group, scans):
    if kind == "street":
        return {"generator": "lidar_street", "label": f"street {group}",
                "params": {"scans": scans, "layout_seed": group, "random_yaw": True}}
    if kind == "room":
        return {"generator": "room_scan", "label": f"room {group}",
                "params": {"views": scans, "image_scale": 0.5, "layout_seed": group,
                           "objects": room_objects(group)}}
    return {"generator": "object_pairs", "label": f"mesh {group}",
            "params": {"meshes": group, "points": 8192, "pairs_per_mesh": scans}}


def export_scans(pcbench, seeds, scans, leaf_m, workdir, log, kind="street"):
    """Voxelised scans (a list of float32 [n,3] arrays) of `scans` scans of each group (layout
    seed or mesh), their poses (float64 4x4 T_world_scan; identity for objects) and their group.
    leaf_m 0 = no voxel grid."""
    manifest = {
        "name": "usip_training_data",
        "description": "training clouds of learned/usip (reserved layout seeds or training-split "
                       "meshes)",
        "seed": 1,
        "datasets": [dataset_entry(kind, s, scans) for s in seeds],
        "stages": {"detector": [{"method": "random"}]},
        "metrics": ["repeatability"],
    }
    mpath = os.path.join(workdir, "manifest.json")
    with open(mpath, "w") as f:
        json.dump(manifest, f, indent=1)
    out = os.path.join(workdir, "export")
    subprocess.run([pcbench, "dataset", mpath, "--export", out], check=True,
                   stdout=subprocess.DEVNULL)
    clouds, poses, streets = [], [], []
    folders = sorted((d for d in os.listdir(out) if os.path.isdir(os.path.join(out, d))),
                     key=lambda d: int(d.split("_")[0]))
    for seed, folder in zip(seeds, folders):
        rows = {}
        if os.path.exists(os.path.join(out, folder, "poses.txt")):
            with open(os.path.join(out, folder, "poses.txt")) as f:
                rows = {w[0]: w[1:] for w in (line.split() for line in f) if len(w) == 13}
        names = sorted(f for f in os.listdir(os.path.join(out, folder))
                       if f.endswith(".ply") and f.count(".") == 1)  # not .gt/.b/.mesh
        for name in names:
            src = os.path.join(out, folder, name)
            dst = src
            if leaf_m > 0:
                dst = src[:-4] + ".voxel.ply"
                subprocess.run([pcbench, "apply", "voxel_grid", src, dst, "-p",
                                f"leaf_m={leaf_m}"], check=True, stdout=subprocess.DEVNULL)
            clouds.append(read_ply_xyz(dst))
            t = torch.eye(4, dtype=torch.float64)
            if name[:-4] in rows:
                t[:3, :] = torch.tensor([float(x) for x in rows[name[:-4]]]).reshape(3, 4)
            poses.append(t)
            streets.append(seed)
        log(f"data: exported {folder} ({len(names)} scans)")
    return clouds, poses, streets


def build(pcbench, seeds, scans, normal_radius_m, leaf_m, log, kind="street", min_points=0):
    """{xyz: [S] float32 [n,3] tensors, feat: [S] [n,4] tensors, info} for the scans of
    `seeds` (layout seeds or meshes); scans with fewer than min_points points are left out
    (counted in info)."""
    torch.set_num_threads(1)  # small ops; a busy second core makes 2 threads 10x slower here
    with tempfile.TemporaryDirectory(prefix="pcb-usip-data-") as work:
        clouds, poses, streets = export_scans(pcbench, seeds, scans, leaf_m, work, log, kind)
    kept = [i for i, c in enumerate(clouds) if len(c) >= min_points]
    dropped = len(clouds) - len(kept)
    if dropped:
        log(f"data: {dropped} of {len(clouds)} clouds have fewer than {min_points} points: left "
            "out")
    clouds = [clouds[i] for i in kept]
    poses = [poses[i] for i in kept]
    streets = [streets[i] for i in kept]
    xyz, feat = [], []
    t0 = time.time()
    for i, c in enumerate(clouds):
        p = torch.from_numpy(c)
        xyz.append(p)
        feat.append(normals_curvature(p, normal_radius_m))
        if (i + 1) % 40 == 0 or i + 1 == len(clouds):
            log(f"data: features of {i + 1}/{len(clouds)} scans ({time.time() - t0:.0f} s)")
    h = hashlib.sha256()
    for a, b in zip(xyz, feat):
        h.update(a.numpy().tobytes())
        h.update(b.numpy().tobytes())
    info = {"kind": kind, "generator": dataset_entry(kind, seeds[0], scans)["generator"],
            "layout_seeds": list(seeds), "scans_per_seed": scans,
            "entry": dataset_entry(kind, seeds[0], scans),
            "voxel_leaf_m": leaf_m, "normal_radius_m": normal_radius_m,
            "points_per_scan": [int(len(c)) for c in clouds], "dropped_below_points": dropped,
            "sha256": h.hexdigest()}
    if kind == "street":
        info["random_yaw"] = True
    return {"xyz": xyz, "feat": feat, "poses": poses, "streets": streets, "info": info}


def load_or_build(cache, **kw):
    """The data of build(**kw), cached in `cache` (rebuilt when any setting differs)."""
    return cached_build(cache, build, kw)


if __name__ == "__main__":
    sys.exit("run learned/usip/train.py (scripts/train usip)")
