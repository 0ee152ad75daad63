"""Writes the model card (README.md) of a trained USIP model folder from the metadata stored in
its TorchScript file and its history.json: `python3 learned/usip/card.py models/usip`."""
import json
import os
import sys

import torch

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, ROOT)
from learned.common.card import finish_card  # noqa: E402
from learned.usip.data import KINDS  # noqa: E402
from learned.usip.model import UsipDetector  # noqa: E402

ROTATION = {"z": "rotation about z U(0, 2π)", "y": "rotation about the camera's y axis "
            "(vertical in the room) U(0, 2π)", "so3": "uniformly random rotation"}
HELD_OUT = {"street": "held-out street", "room": "held-out room", "objects": "held-out meshes"}


def read_meta(path):
    extra = {"pcbench.json": ""}
    model = torch.jit.load(path, _extra_files=extra)
    return model, json.loads(extra["pcbench.json"])


def stored_command(training):
    """The retrain command of the metadata; models exported before the trainer dropped the
    --pcbench value kept the binary's absolute path in it, which the card leaves out."""
    words = training.get("command", "scripts/train usip").split()
    return " ".join(w for w in words if not (w.startswith("/") and w.endswith("/pcbench")))


def write_card(folder):
    model, meta = read_meta(os.path.join(folder, "usip.pt"))
    with open(os.path.join(folder, "history.json")) as f:
        history = json.load(f)
    t, pre = meta["training"], meta["preprocess"]
    d, v = t["dataset"], t["validation"]
    params = sum(p.numel() for p in UsipDetector().parameters())  # the frozen file has none
    first_val, last_val = history["val"][0], history["val"][-1]
    head = history["train"][:50]
    kind, u = t.get("kind", "street"), t.get("scale", 1.0)
    rot = ROTATION[t.get("rotation", "z")]
    folder_name = os.path.basename(os.path.normpath(folder))
    if kind == "objects":
        groups = (f"{len(d['layout_seeds'])} meshes ({', '.join(d['layout_seeds'])}) × "
                  f"{d['scans_per_seed']} samples = {len(d['points_per_scan'])} clouds for "
                  f"training; validation: {', '.join(v['layout_seeds'])} × "
                  f"{v['scans_per_seed']} samples. The meshes are the upsamplers' training "
                  "split (learned/upsampling/data.py): the trainer refuses a mesh that a "
                  "manifest under `experiments/` or a generator default names, so no evaluation "
                  "sees one.")
        thinning = (f"No voxel grid (the evaluation's object clouds have none), "
                    f"{min(d['points_per_scan'])}–{max(d['points_per_scan'])} points")
    else:
        unit = "scans" if kind == "street" else "views"
        groups = (f"layout seeds {d['layout_seeds']} × {d['scans_per_seed']} {unit} = "
                  f"{len(d['points_per_scan'])} {unit} for training"
                  + (f" ({d['dropped_below_points']} with fewer than {pre['points']} points "
                     "left out)" if d.get("dropped_below_points") else "")
                  + f"; validation: layout seed(s) {v['layout_seeds']} × "
                  f"{v['scans_per_seed']} {unit}. Layout seeds 9000–9999 are reserved for "
                  "training learned models: `tests/learned/test_usip.py` fails if a manifest "
                  "under `experiments/` evaluates on one (the evaluations use other "
                  + ("streets)." if kind == "street" else "rooms)."))
        thinning = (f"Each {unit[:-1]} through a {d['voxel_leaf_m']} m voxel grid (as the "
                    "evaluation manifests do before their detectors), "
                    f"{min(d['points_per_scan'])}–{max(d['points_per_scan'])} points")
    if folder_name == "usip":
        run_as = "Run it as the detector `usip` (default model `usip/usip.pt`, i.e. this file)"
    else:
        run_as = (f"Run it as the detector `usip` with `\"model\": \"{folder_name}/usip.pt\"` "
                  "(its own N, M and feature radius are the defaults then)")
    lines = [
        f"# `{folder_name}` — USIP keypoint detector, trained here ({kind} kind)",
        "",
        "The USIP detector of papers/002 (Li & Lee, ICCV 2019) in a small version that trains on "
        "this project's 2-core CPU within an hour: network and losses written for pcbench from "
        "docs/learned_brief.md (`learned/usip/model.py`, `losses.py`), trained by "
        f"`learned/usip/train.py --kind {kind}` on simulated data the harness makes. **A "
        "baseline, not a reproduction**: smaller network, fewer points and nodes, simulated "
        "data and a few thousand pairs instead of the paper's tens of thousands × hundreds of "
        "epochs.",
        "",
        f"{run_as}: `pcbench list methods` gives its parameters; docs/learned.md the contract.",
        "",
        "## Network",
        f"- kNN variant of the feature-proposal network, {params:,} parameters (paper: "
        "1,198,724): each node groups its 32 nearest points (coordinates relative to the node, "
        "normal, curvature), PointNet 7→64→64→64, max, tile + concat, 128→64→64, max = F1 (64); "
        "kNN module over the 8 nearest nodes: 67→128→128→128, max, tile + concat, "
        "256→256→256, max = F2 (256); head 320→256→128→4 (last layer N(0, 1e-4), bias 0): "
        "keypoint = node + offset, σ = softplus + 1e-3. BatchNorm + ReLU between layers.",
        f"- Sizes at training and at inference: N = {pre['points']} points, M = {pre['nodes']} "
        f"nodes (FPS over a random {pre['node_subset']:g} of the N points from a random start), "
        "32 points per node, K = 8 nodes in the kNN module (the paper: N 16384, M 512, K 16: the "
        "same K/M ratio).",
        f"- A detector gives at most M = {pre['nodes']} keypoints per cloud: a K = 512 request "
        f"(papers/002's largest) gets {pre['nodes']} detections and {512 - pre['nodes']} seeded "
        "padding points (counted by the fixed-count protocol as `padded`); K ≤ "
        f"{pre['nodes']} needs none unless the σ threshold or NMS removes detections.",
        "- Selection: smallest σ first (the adapter returns response = −σ), optional NMS radius "
        "and σ threshold (`nms_radius_m`, `sigma_max`; off by default).",
        "",
        "## Training data (kept apart from every evaluation)",
        f"- {KINDS[kind]}: {groups}",
        f"- {thinning}; normals and curvature at r = {d['normal_radius_m']} m on the whole cloud "
        "(learned/common/features.py, the C++ adapter's definition).",
        f"- Per pair (USIP's protocol): two independent random N-point subsets of one cloud, one "
        f"{rot} and scale U(0.9, 1.1) for both, then a random pose for the second (such a "
        f"rotation, translation U(−{0.5 * u:g}, {0.5 * u:g})³ m), jitter N(0, {0.04 * u:g}) "
        f"clipped at {0.12 * u:g} m on points and nodes, N(0, 0.01) clipped at 0.05 on the "
        "features.",
        f"- Data hash (SHA-256 of the training clouds and features): `{t['data_hash']}`.",
        f"- Regenerate: `{stored_command(t)}` (makes the data with the harness, trains, "
        "exports this folder; resumable).",
        "",
        "## Training",
        f"- Loss L = L_c + λ (L_p(src) + L_p(dst)), probabilistic chamfer + point-to-point, "
        f"λ = {t['lambda']:g}; Adam lr {t['lr']:g} (halved at 50 % and 75 % of the "
        f"iterations), {t['pairs_per_batch']} pairs per batch (BatchNorm sees "
        f"{2 * t['pairs_per_batch']} clouds), seed {t['seed']}.",
        f"- {t['iters']} iterations = {t['iters'] * t['pairs_per_batch']} pairs"
        + (" (stopped early by the time cap)" if t.get("stopped_early") else "") + ".",
        f"- Wall time on this project's 2-core machine: {t['wall_s'] / 60:.1f} min training "
        f"({t['wall_s'] / t['iters']:.2f} s per iteration, "
        f"{t['iters'] * t['pairs_per_batch'] / t['wall_s']:.2f} pairs/s) plus "
        + (f"{t['data_s'] / 60:.1f} min making the data" if t['data_s'] >= 30
           else "the data from the cache of an earlier run (making it takes "
              + {"street": "about 3.5 min", "room": "about a minute",
                 "objects": "seconds"}[kind] + ")")
        + f"; torch {meta['torch_version']}, "
        f"{t.get('threads', 2)} thread(s).",
        f"- Losses: training {sum(h['loss'] for h in head) / len(head):.3f} (first 50 "
        f"iterations) → {t['final_train_loss']:.3f} (last 50); validation ({HELD_OUT[kind]}, "
        f"fixed pairs) {first_val['loss']:.3f} at start → {last_val['loss']:.3f} (L_c "
        f"{last_val['lc']:.3f}, L_p {last_val['lp']:.3f}).",
        f"- Validation repeatability of the 128 smallest-σ keypoints ({0.5 * u:g} m, "
        f"{HELD_OUT[kind]}): "
        f"{first_val['rep128']:.3f} untrained → {last_val['rep128']:.3f}"
        + (f"; 128 random FPS nodes of the same clouds (no network): "
           f"{t['val_rep128_nodes']:.3f}" if "val_rep128_nodes" in t else "") + ".",
    ]
    finish_card(folder, lines, t["commit"], meta["deviations"])


if __name__ == "__main__":
    write_card(sys.argv[1] if len(sys.argv) > 1 else "models/usip")
