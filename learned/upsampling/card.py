"""Writes the model card (README.md) of a trained upsampler folder from the metadata stored in its
TorchScript file and its history.json: `python3 learned/upsampling/card.py models/pu_net`."""
import json
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, ROOT)

import torch  # noqa: E402

from learned.common.card import finish_card  # noqa: E402

from learned.upsampling.models import GENERATORS, GPUGANDiscriminator, PUGANDiscriminator, \
    parameter_count  # noqa: E402

TITLES = {"pu_net": "PU-Net (Yu et al., CVPR 2018)",
          "pu_gan": "PU-GAN (Li et al., ICCV 2019)",
          "gpu_gan": "GPU-GAN (papers/001, Appl. Sci. 2022)",
          "mpu": "MPU (3PU, Wang et al., CVPR 2019)"}
NETWORK = {
    "pu_net": "PU-Net: four PointNet++ set abstractions (P, P/2, P/4, P/8 centroids, 32 samples "
              "per ball, MLPs 3-32-32-64, 67-64-64-128, 131-128-128-256, 259-256-256-512), the "
              "three coarser levels interpolated to the P points (3-NN) and reduced to 64 "
              "channels, [up4, up3, up2, SA1, xyz] = 259 channels through r separate "
              "259-256-128 branches, concatenated along the points, 128-64-3. ReLU, no BN.",
    "pu_gan": "PU-GAN generator: Linear 3-24, four dense edge-convolution blocks (feature kNN "
              "k 16, growth 24; widths 120, 240, 360, 480), the up-down-up expansion unit (480-"
              "128; r copies with 2-D grid codes, self-attention, 130-256-128; down r x 128-256-"
              "128; residual up), 128-64-3. ReLU, no BN. Discriminator (training only): 3-32-64 + "
              "global max, self-attention, 128-128-256, max, 256-256-1.",
    "gpu_gan": "Generator: the PU-GAN generator (as models/pu_gan). Discriminator (training "
               "only, reconstructed): 3-32-64 + global max (128), FPS pooling to 1/4 of the "
               "points with max over the 8 nearest, three densely connected graph convolutions "
               "(growth 64, kNN 8 in xyz, W_c f_p + W_n mean f_q, LeakyReLU 0.2), 320-64-1 per "
               "point, mean.",
    "mpu": "MPU (3PU): two x2 levels with their own weights; each: Linear 3-24, four dense "
           "edge-convolution blocks (feature kNN 32, growth 12, 3 layers; 24-channel prep layers; "
           "widths 84, 144, 204, 264), level 2 adding 0.2 x the feature-and-distance-weighted "
           "features of the 5 nearest level-1 points, two copies per point with the 1-D codes "
           "±0.2, 265-128-128-64-3 offsets from the copied point; level 2 runs on level 1's "
           "output renormalised. ReLU, no BN.",
}


def read_meta(path):
    extra = {"pcbench.json": ""}
    model = torch.jit.load(path, _extra_files=extra)
    return model, json.loads(extra["pcbench.json"])


def write_card(folder, name):
    _, meta = read_meta(os.path.join(folder, name + ".pt"))
    with open(os.path.join(folder, "history.json")) as f:
        history = json.load(f)
    t, pre = meta["training"], meta["preprocess"]
    d, v = t["dataset"], t["validation"]
    p, r = pre["points"], meta["up_ratio"]
    g_params = parameter_count(GENERATORS[name](p, r))
    d_params = {"pu_net": 0, "mpu": 0, "pu_gan": parameter_count(PUGANDiscriminator()),
                "gpu_gan": parameter_count(GPUGANDiscriminator())}[name]
    vals = history["val"]
    first, last = vals[0], vals[-1]
    phases = ([f"phase A (generator alone, shared with the other GAN: "
               f"build/train/pugan_phase_a): {t['phase_a_iters']} iterations, "
               f"{t['phase_a_wall_s'] / 60:.1f} min; phase B (with the discriminator): "
               f"{t['iters']} iterations, {t['wall_s'] / 60:.1f} min"]
              if "phase_a_iters" in t else
              [f"{t['iters']} iterations, {t['wall_s'] / 60:.1f} min"])
    total_s = t["wall_s"] + t.get("phase_a_wall_s", 0.0)
    losses = {
        "pu_net": "100 · EMD (approximate, PU-GAN's approxmatch, / patch radius) + PU-Net's "
                  "repulsion (4 nearest, h 0.03, radius 0.07)",
        "pu_gan": "phase A: 100 · EMD + 10 · uniform (PU-GAN's code) + 1 · repulsion (h 0.001); "
                  "phase B adds 0.5 · LSGAN (PU-GAN's discriminator, lr 1e-4)",
        "mpu": "50 · Chamfer (3PU's: both mean squared directions) + repulsion (h 0.001) per "
               "curriculum stage: level 1 alone on the ×2 ground truth (weight 2), level 2's "
               "weights alone, then all with 3PU's Chamfer threshold 2",
        "gpu_gan": "phase A as PU-GAN's; phase B: 100 · (CD + EMD) + 20 · uniform (the paper's "
                   "form) + 1 · LSGAN with ½ factors (GPU-GAN's discriminator, lr 1e-4)",
    }[name]
    lines = [
        f"# `{os.path.basename(os.path.normpath(folder))}` — {TITLES[name]} upsampler, "
        "trained here",
        "",
        f"The {TITLES[name].split(' (')[0]} upsampler of papers/001's Table 1 in a small "
        "version that trains on this project's 2-core CPU within the hour: written for pcbench "
        "from docs/learned_brief.md (`learned/upsampling/models.py`, `losses.py`), trained by "
        f"`learned/upsampling/training.py` on patches of CGAL catalogue meshes the harness samples. "
        "**A baseline, not a reproduction**: smaller patches, no x6-then-FPS step, other "
        "training meshes and minutes of CPU instead of a GPU's hours.",
        "",
        f"Run it as the upsampler `{name}` (default model `{name}/{name}.pt`, i.e. this "
        "file) or as `torchscript_upsampler` with `model`: `pcbench list upsamplers` gives the "
        "parameters; docs/learned.md the contract and the patch protocol.",
        "",
        "## Network",
        f"- {NETWORK[name]}",
        f"- Generator {g_params:,} parameters"
        + (f", discriminator {d_params:,} (not exported)" if d_params else "") + ".",
        f"- Patch of P = {p} input points → r P = {r * p} points (r = {r}); the harness cuts "
        f"floor(N / {p} · {pre['seeds_ratio']}) patches of a shape of N points "
        "(docs/learned.md).",
        "",
        "## Training data (kept apart from every evaluation)",
        f"- {len(d['meshes'])} CGAL catalogue meshes: {', '.join(d['meshes'])}; "
        f"validation: {', '.join(v['meshes'])}. None is named by a manifest under "
        "`experiments/` or held by a dataset generator's default (the trainer checks it before "
        "training, `tests/learned/test_upsampling.py` in CI).",
        f"- Per mesh {d['samples_per_mesh']} ground truths of `upsample_shapes` (unit-sphere "
        f"mesh, {d['gt_points']} Poisson-disk points, seeds 1..{d['samples_per_mesh']}), "
        f"{d['patches_per_sample']} FPS seeds each, a patch = the {d['patch_size']} nearest "
        f"points of a seed by distance: {d['patches']} patches. A sample takes a patch's "
        f"{r * p} nearest as ground truth and {p} of them by PU-GAN's non-uniform index "
        "sampling as input, normalised by the ground truth's centroid and radius; augmentation: "
        "the same rotation about z and scale U(0.8, 1.2) for both, jitter σ 0.01 clipped at "
        "0.03 on the input.",
        f"- Data hash (SHA-256 of the training patches): `{t['data_hash']}`.",
        f"- Regenerate: `{t['command']}` (makes the data with the harness, trains, exports "
        "this folder; resumable).",
        "",
        "## Training",
        f"- Loss: {losses}. Adam lr {t['lr']:g} for G (constant), weight decay "
        f"{t['weight_decay']:g}; batch {t['batch']}; seed {t['seed']}.",
        "- " + "; ".join(phases) + f": {total_s / 60:.1f} min of training on this project's "
        f"2-core machine ({t['threads']} thread(s), torch {meta['torch_version']}), "
        f"{t['patches_per_s']:.2f} patches/s.",
        f"- Training loss of the last 50 iterations: {t['final_train_loss']:.4f}.",
        f"- Validation (fixed inputs from the held-out meshes, no augmentation): CD "
        f"{first['cd']:.5f} → {last['cd']:.5f}, EMD {first['emd']:.4f} → {last['emd']:.4f} "
        "(untrained → trained; unit-sphere patch units).",
    ]
    finish_card(folder, lines, t["commit"], meta["deviations"])


if __name__ == "__main__":
    folder = sys.argv[1] if len(sys.argv) > 1 else "models/pu_net"
    write_card(folder, os.path.basename(os.path.normpath(folder)))
