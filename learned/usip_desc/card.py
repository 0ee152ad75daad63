"""Writes the model card (README.md) of a trained descriptor folder (models/usip_desc,
models/usip_desc_rs) from the metadata in its TorchScript file and its history.json."""
import json
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, ROOT)

from learned.common.card import finish_card  # noqa: E402
from learned.usip.card import read_meta  # noqa: E402
from learned.usip_desc.model import UsipDescriptor  # noqa: E402


def write_card(folder, name):
    _, meta = read_meta(os.path.join(folder, name + ".pt"))
    with open(os.path.join(folder, "history.json")) as f:
        history = json.load(f)
    t = meta["training"]
    d, v = t["dataset"], t["validation"]
    params = sum(p.numel() for p in UsipDescriptor(samples=t["samples"], radius=t["radius_m"],
                                                    dim=meta["dim"]).parameters())
    usip = t["keypoints"] == "usip"
    first, last = history["val"][0], history["val"][-1]
    head = history["train"][:50]
    title = ('"Our Desc." trained on USIP keypoints ("Desc. w. USIP")' if usip else
             '"Our Desc." trained on random keypoints with w = 1 ("Desc. w. RS")')
    lines = [
        f"# `{name}` — {title}, reconstructed, trained here",
        "",
        "The keypoint descriptor of papers/002's supplement §D, **reconstructed**: the paper "
        "shows its layers only in a figure our copy lacks, so this is a 3DFeat-Net-style "
        "PointNet on the ball around each keypoint (`learned/usip_desc/model.py`), trained by "
        "`learned/usip_desc/train.py` with the σ-weighted triplet loss of Eq. 2–3 and strong "
        "supervision from the training pairs' true poses (the paper: weak supervision, Eq. 1, "
        "on KITTI/Oxford — a stated deviation). A baseline, not a reproduction.",
        "",
        f"Run it as the descriptor `{name}`"
        + (" (default model `usip_desc/usip_desc.pt`)" if usip else
           f" (`torchscript_descriptor` with `model` = `{name}/{name}.pt`)")
        + "; docs/learned.md gives the contract.",
        "",
        "## Network and its constants",
        f"- r = {t['radius_m']:g} m ball radius; L = {t['samples']} points per ball (the "
        "keypoint's nearest points, those beyond r replaced by the nearest one); coordinates "
        "relative to the keypoint, turned about z so that the ball's centroid lies on +x (a "
        "geometric azimuth frame: 3DFeat-Net learns this angle), divided by r; normals turned "
        "the same way, curvature as is.",
        f"- PointNet 7→32→64→96, max, tile + concat, 192→96→96, max, 96→96→{meta['dim']} "
        f"(BatchNorm + ReLU between layers), L2-normalised: {meta['dim']} values, "
        f"{params:,} parameters.",
        f"- Loss (Eq. 3): Σ_m w_m [‖f_m − f'_i‖ − ‖f_m − f'_j‖ + γ]_+ over the anchors with a "
        f"positive, γ = {t['gamma']:g}; positive i: the nearest keypoint of X' after the true "
        f"pose, closer than ρ = {t['rho_m']:g} m; negative j: for a random half of the anchors "
        "a random keypoint of X' farther than ρ, for the other half the nearest one farther than "
        "ρ (hard negatives, §D.2).",
        (f"- Weights (Eq. 2): w_m = M ŵ_m / Σ ŵ, ŵ_m = [ξ − σ_m]_+, ξ = {t['xi']:.4f} (the "
         f"{t['xi_quantile']:g} quantile of the training keypoints' σ, from the training "
         "scans only)." if usip else "- Weights: w_m = 1 (random keypoints have no σ)."),
        f"- Keypoints: {t['kp_per_cloud']} per cloud, "
        + (f"the smallest-σ of the USIP detector `{t['detector']}` (the adapter's "
           "preprocessing: random N-point subset, FPS nodes from a random start)" if usip else
           "uniformly random points of the scan") + ", 2 draws per scan.",
        "",
        "## Training data (kept apart from every evaluation)",
        f"- The USIP detector's streets: `lidar_street` layout seeds {d['layout_seeds']} × "
        f"{d['scans_per_seed']} scans, {d['voxel_leaf_m']} m voxel grid, features at r = "
        f"{d['normal_radius_m']} m; pairs: two scans of one street closer than "
        f"{t['pair_distance_m']:g} m, each turned by its own random rotation about z. "
        f"Validation: layout seed(s) {v['layout_seeds']} × {v['scans_per_seed']} scans. Seeds "
        "9000–9999 are reserved for training (tests/learned/test_usip.py checks that no "
        "experiment evaluates on one).",
        f"- Data hash: `{t['data_hash']}`.",
        "- Regenerate: `scripts/train usip_desc`"
        + ("" if usip else " --keypoints random") + ".",
        "",
        "## Training",
        f"- Adam lr {t['lr']:g} (halved at 50 % and 75 %), {t['pairs_per_iteration']} pairs "
        f"per iteration, {t['iters']} iterations"
        + (" (stopped early by the time cap)" if t.get("stopped_early") else "")
        + f", seed {t['seed']}.",
        f"- Wall time on this project's 2-core machine: {t['wall_s'] / 60:.1f} min training "
        f"({t['iters'] * t['pairs_per_iteration'] / t['wall_s']:.2f} pairs/s) plus "
        f"{t['data_s'] / 60:.1f} min for data and keypoints; torch {meta['torch_version']}.",
        f"- Loss: training {sum(h['loss'] for h in head) / len(head):.3f} (first 50 "
        f"iterations) → {t['final_train_loss']:.3f} (last 50); validation {first['loss']:.3f} "
        f"→ {last['loss']:.3f}.",
        f"- Validation (held-out street, on {'USIP' if usip else 'random'} keypoints like the "
        f"training, so the two variants' numbers are not comparable: papers/002's Table 2 "
        f"compares them on one detector): share of the repeatable keypoints (a keypoint of X' "
        f"within ρ) whose nearest descriptor in X' is that keypoint: {first['match']:.3f} "
        f"untrained → {last['match']:.3f}.",
    ]
    finish_card(folder, lines, t["commit"], meta["deviations"])


if __name__ == "__main__":
    folder = sys.argv[1] if len(sys.argv) > 1 else "models/usip_desc"
    write_card(folder, os.path.basename(os.path.normpath(folder)))
