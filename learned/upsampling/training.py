"""Trains a learned upsampler (PU-Net, MPU, PU-GAN or GPU-GAN) on harness-made patches of
catalogue meshes no experiment evaluates on, and exports its generator as a TorchScript model
with its card (models/<name>/). Run through `scripts/train pu_net|mpu|pu_gan|gpu_gan` (builds
pcbench first).

PU-Net trains alone (100 EMD + PU-Net's repulsion); MPU alone with its curriculum (train_mpu). PU-GAN and GPU-GAN share phase A (the PU-GAN
generator with 100 EMD + 10 uniform + 1 repulsion, no discriminator, docs/learned_brief.md §8),
cached in build/train/pugan_phase_a and reused by whichever runs second with the same settings;
phase B adds the method's discriminator: PU-GAN's with LSGAN weight 0.5, GPU-GAN's (dense graph
convolutions, reconstructed) with CD + EMD (100), the paper's uniform loss (20) and LSGAN with
1/2 factors (1). One discriminator step, then one generator step per batch (TTUR: lr 1e-3 for G,
1e-4 for D).

Resumable: a checkpoint every --checkpoint-every iterations in --work; a rerun with the same
settings continues from it. Progress (losses, s/iteration, time left) goes to stdout and
--work/log.txt.
"""
import argparse
import copy
import json
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, ROOT)

import torch  # noqa: E402

from learned.common import trainer  # noqa: E402
from learned.common.prims import farthest_point_sample  # noqa: E402
from learned.upsampling import data as updata  # noqa: E402
from learned.upsampling import losses as L  # noqa: E402
from learned.upsampling.models import GENERATORS, GPUGANDiscriminator, \
    PUGANDiscriminator  # noqa: E402

TITLES = {"pu_net": "PU-Net", "pu_gan": "PU-GAN", "gpu_gan": "GPU-GAN", "mpu": "MPU"}


class Pair:
    """Two modules (or optimizers) checkpointed as one."""

    def __init__(self, **parts):
        self.parts = parts

    def state_dict(self):
        return {k: v.state_dict() for k, v in self.parts.items()}

    def load_state_dict(self, state):
        for k, v in self.parts.items():
            v.load_state_dict(state[k])


def add_args(ap, name):
    ap.add_argument("--pcbench", default=os.path.join(ROOT, "build", "pcbench"),
                    help="the pcbench binary that makes the data (default build/pcbench)")
    ap.add_argument("--out", default=os.path.join(ROOT, "models", name),
                    help=f"model folder to write: {name}.pt, README.md (card), loss.png, "
                         f"history.json (default models/{name})")
    ap.add_argument("--work", default=os.path.join(ROOT, "build", "train", name),
                    help=f"data cache, checkpoints and log (default build/train/{name})")
    ap.add_argument("--data", default=os.path.join(ROOT, "build", "train", "upsampling_data"),
                    help="cache of the training and validation patches, shared by the "
                         "upsamplers (default build/train/upsampling_data)")
    ap.add_argument("--patch-points", type=int, default=128, help="input points per patch P")
    ap.add_argument("--ratio", type=int, default=4, help="up ratio r (output r P per patch)")
    ap.add_argument("--batch", type=int, default=16, help="patches per batch")
    ap.add_argument("--samples", type=int, default=2,
                    help="Poisson-disk ground truths (seeds 1..) per training mesh")
    ap.add_argument("--patches", type=int, default=200, help="patches per ground truth")
    ap.add_argument("--val-patches", type=int, default=64,
                    help="validation patches (fixed inputs, held-out meshes)")
    ap.add_argument("--lr", type=float, default=5e-4 if name == "mpu" else 1e-3,
                    help="Adam learning rate of G (constant; default 1e-3, MPU 5e-4 as 3PU)")
    ap.add_argument("--weight-decay", type=float, default=1e-5,
                    help="L2 regulariser of G (Adam weight_decay; the originals' 1e-5)")
    ap.add_argument("--iters", type=int, default=100000,
                    help="iteration cap (the time caps stop first at the defaults)")
    ap.add_argument("--minutes", type=float, default=35 if name in ("pu_gan", "gpu_gan") else 60,
                    help="training time in minutes (GANs: of phase B; default 60, 35 for the "
                         "GANs)")
    ap.add_argument("--val-every", type=int, default=50, help="validate every N iterations")
    ap.add_argument("--checkpoint-every", type=int, default=10, help="checkpoint interval")
    ap.add_argument("--seed", type=int, default=1, help="seed of init, batches, augmentation")
    ap.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
    if name in ("pu_gan", "gpu_gan"):
        ap.add_argument("--lr-d", type=float, default=1e-4, help="Adam learning rate of D")
        ap.add_argument("--pretrain-minutes", type=float, default=25,
                        help="phase A (shared by pu_gan and gpu_gan): G alone, minutes")
        ap.add_argument("--pretrain-work", default=os.path.join(ROOT, "build", "train",
                                                                "pugan_phase_a"),
                        help="phase A's checkpoints (default build/train/pugan_phase_a)")


def load_data(args, log):
    t0 = time.time()
    train = updata.load_or_build(os.path.join(args.data, "train.pt"), pcbench=args.pcbench,
                                 meshes=updata.TRAIN_MESHES, samples=args.samples,
                                 patches=args.patches, log=log)
    val = updata.load_or_build(os.path.join(args.data, "val.pt"), pcbench=args.pcbench,
                               meshes=updata.VALIDATION_MESHES, samples=1, patches=40, log=log)
    return train, val, time.time() - t0


def validation_batches(val, args):
    gen = torch.Generator().manual_seed(12345)
    rows = torch.randperm(val["patches"].shape[0], generator=gen)[:args.val_patches].tolist()
    return [updata.make_batch(val["patches"], rows[i:i + 16], args.patch_points, args.ratio,
                              gen, augment=False) for i in range(0, len(rows), 16)]


def run(ns, data, phase, model, opt, step, gen, log, start_history=None, offset=0):
    """Trains `model` with `step(batch) -> {term: value}` until ns.minutes of training time (or
    ns.iters), validating and checkpointing in ns.work (its checkpoint valid for the other
    settings of `ns`); history entries carry the phase-local `iter` and the global `step`
    (offset + iter). Returns (history, iterations, seconds)."""
    train, val_batches = data
    os.makedirs(ns.work, exist_ok=True)
    ckpt = trainer.Checkpoint(ns)
    history, start, train_s = ckpt.resume(model, opt, gen, log)
    if start == 0 and start_history is not None:
        history = start_history
    if ckpt.commit is None:  # a checkpoint written before checkpoints kept it
        ckpt.commit = ns.commit
    history["commit"] = ckpt.commit  # the code that trained this phase
    if start > 0 and train_s >= ns.minutes * 60:
        log(f"{phase}: done before ({start} iterations, {train_s / 60:.1f} min)")
        return history, start, train_s
    gmodel = model.parts["g"] if isinstance(model, Pair) else model

    def validate(it):
        gmodel.eval()
        with torch.no_grad():
            cd = emd = 0.0
            for x, gt, _ in val_batches:
                y = gmodel(x)
                cd += L.chamfer(y, gt).item() / len(val_batches)
                emd += L.emd(y, gt).item() / len(val_batches)
        gmodel.train()
        history["val"].append({"iter": it, "step": offset + it, "phase": phase,
                               "loss": 100 * emd, "cd": cd, "emd": emd})
        log(f"{phase} validation at {it}: CD {cd:.5f}, EMD {emd:.4f} (held-out meshes)")

    if start == 0 and not any(h.get("phase") == phase for h in history["val"]):
        validate(0)
    it = start
    n = train["patches"].shape[0]
    for it in range(start + 1, ns.iters + 1):
        t0 = time.time()
        rows = torch.randint(n, (ns.batch,), generator=gen).tolist()
        batch = updata.make_batch(train["patches"], rows, ns.patch_points, ns.ratio, gen,
                                  augment=True)
        terms = step(batch, train_s)
        dt = time.time() - t0
        train_s += dt
        history["train"].append(dict(iter=it, step=offset + it, phase=phase, s=dt, **terms))
        if it % 10 == 0:
            left = max(0.0, ns.minutes * 60 - train_s) / 60
            log(f"{phase} iter {it} " + " ".join(f"{k} {v:.4f}" for k, v in terms.items()) +
                f" {dt:.2f} s/iter, {it * ns.batch / train_s:.1f} patches/s, "
                f"{left:.1f} min left (of {n} patches)")
        if trainer.end_of_iteration(ns, it, train_s, history, validate,
                                    lambda: ckpt.save(model, opt, gen, history, it, train_s),
                                    log):
            break
    ckpt.save(model, opt, gen, history, it, train_s)
    return history, it, train_s


def settings(args, **over):
    """The options of one training phase: args without what does not define it."""
    ns = copy.copy(args)
    del ns.data  # where the patches are cached (their content is keyed by the data options)
    for k, v in over.items():
        setattr(ns, k, v)
    return ns


def generator_setup(args, name):
    """(generator, its Adam, the batch generator) of a training from args.seed."""
    torch.manual_seed(args.seed)
    g = GENERATORS[name](args.patch_points, args.ratio)
    opt = torch.optim.Adam(g.parameters(), lr=args.lr, betas=(0.9, 0.999),
                           weight_decay=args.weight_decay)
    return g, opt, torch.Generator().manual_seed(args.seed)


def train_pu_net(args, data, log):
    g, opt, gen = generator_setup(args, "pu_net")

    def step(batch, _trained_s):
        x, gt, radius = batch
        y = g(x)
        rec = L.emd(y, gt, radius)
        rep = L.repulsion_punet(y)
        loss = 100 * rec + rep
        opt.zero_grad()
        loss.backward()
        opt.step()
        return {"loss": loss.item(), "emd": rec.item(), "rep": rep.item()}

    history, it, s = run(settings(args, phase="train"), data, "train", g, opt, step, gen, log)
    return g, history, {"iters": it, "wall_s": s}


def train_mpu(args, data, log):
    """MPU's curriculum (3PU's main_curriculum_interleave.py, shortened to the time cap): the
    first third of the time trains level 1 alone on the x2 ground truth (FPS of the r P ground
    truth to 2P), weight 2; the second third level 2's weights alone on the x4 output; the last
    third every weight, with 3PU's Chamfer threshold (distances beyond 2 x their mean count 0).
    Loss: 50 x Chamfer (sum of both mean squared directions) + repulsion (h 0.001)."""
    g, opt, gen = generator_setup(args, "mpu")
    first = list(g.levels[0].parameters())

    def step(batch, trained_s):
        x, gt, _ = batch
        stage = min(3, 1 + int(3 * trained_s / max(1e-9, args.minutes * 60)))
        if stage == 1:
            y = g.forward_levels(x, 1)
            half = gt.gather(1, farthest_point_sample(gt, gt.shape[1] // 2).unsqueeze(-1)
                             .expand(-1, -1, 3))
            cd, rep = L.chamfer_3pu(y, half), L.repulsion_pugan(y)
            loss = 2 * (50 * cd + rep)
        else:
            y = g(x)
            cd, rep = L.chamfer_3pu(y, gt, 2.0 if stage == 3 else None), L.repulsion_pugan(y)
            loss = 50 * cd + rep
        opt.zero_grad()
        loss.backward()
        if stage == 2:
            for p in first:
                p.grad = None
        opt.step()
        return {"loss": loss.item(), "cd": cd.item(), "rep": rep.item(), "stage": stage}

    history, it, s = run(settings(args, phase="train"), data, "train", g, opt, step, gen, log)
    return g, history, {"iters": it, "wall_s": s}


def phase_a(args, data, log):
    """The shared PU-GAN generator pretraining (no D); returns (G, history, iterations, s)."""
    g, opt, gen = generator_setup(args, "pu_gan")

    def step(batch, _trained_s):
        x, gt, radius = batch
        y = g(x)
        rec, uni, rep = L.emd(y, gt, radius), L.uniform_loss(y), L.repulsion_pugan(y)
        loss = 100 * rec + 10 * uni + rep
        opt.zero_grad()
        loss.backward()
        opt.step()
        return {"loss": loss.item(), "emd": rec.item(), "uni": uni.item(), "rep": rep.item()}

    ns = settings(args, phase="A", work=args.pretrain_work, minutes=args.pretrain_minutes)
    for k in ("lr_d", "pretrain_work", "pretrain_minutes"):  # not phase A's settings
        delattr(ns, k)
    history, it, s = run(ns, data, "A", g, opt, step, gen, log)
    return g, history, it, s


def train_gan(args, name, data, log):
    g, hist_a, iters_a, s_a = phase_a(args, data, log)
    d = PUGANDiscriminator() if name == "pu_gan" else GPUGANDiscriminator()
    opt_g = torch.optim.Adam(g.parameters(), lr=args.lr, betas=(0.9, 0.999),
                             weight_decay=args.weight_decay)
    opt_d = torch.optim.Adam(d.parameters(), lr=args.lr_d, betas=(0.9, 0.999))
    gen = torch.Generator().manual_seed(args.seed + 1)
    half = name == "gpu_gan"

    def step(batch, _trained_s):
        x, gt, radius = batch
        y = g(x)
        ld = L.lsgan_d(d(gt), d(y.detach()), half)
        opt_d.zero_grad()
        ld.backward()
        opt_d.step()
        adv = L.lsgan_g(d(y), half)
        if name == "pu_gan":
            rec, uni, rep = L.emd(y, gt, radius), L.uniform_loss(y), L.repulsion_pugan(y)
            loss = 100 * rec + 10 * uni + rep + 0.5 * adv
            terms = {"emd": rec.item(), "uni": uni.item(), "rep": rep.item()}
        else:
            cd, rec, uni = L.chamfer(y, gt, radius), L.emd(y, gt, radius), \
                L.uniform_loss_paper(y)
            loss = 100 * (cd + rec) + 20 * uni + adv
            terms = {"cd": cd.item(), "emd": rec.item(), "uni": uni.item()}
        opt_g.zero_grad()
        loss.backward()
        opt_g.step()
        return dict(loss=loss.item(), adv=adv.item(), d=ld.item(), **terms)

    start = {"train": list(hist_a["train"]), "val": list(hist_a["val"])}
    history, it, s = run(settings(args, phase="B"), data, "B", Pair(g=g, d=d),
                         Pair(g=opt_g, d=opt_d), step, gen, log, start_history=start,
                         offset=iters_a)
    return g, history, {"iters": it, "wall_s": s, "phase_a_iters": iters_a,
                        "phase_a_wall_s": s_a}


DEVIATIONS = {
    "mpu": [
        "two x2 levels on a patch of P = 128 points (3PU: up to x16, 312-point receptive field, "
        "patches of its own data); layers read from yifita/3PU: growth 12, 3 dense layers, kNN "
        "32, inter-level skip of 0.2 x the feature of 5 nearest lower-level points; no BN",
        "curriculum shortened to the time cap: thirds of level 1 alone (x2 ground truth = FPS "
        "of the x4 one), level 2 alone, both with the Chamfer threshold 2 (3PU: 15k updates per "
        "stage and blending)",
        "loss 50 x CD + repulsion (h 0.001, 4 nearest), Adam lr 5e-4 constant, batch 16 (3PU: "
        "28, 160 epochs)",
        "CGAL catalogue meshes for training (not 3PU's Sketchfab set)"],
    "pu_net": [
        "patch of P = 128 input points, r = 4 (the paper: 1024 points); ball radii scaled by "
        "sqrt(1024 / P) to keep the points per ball",
        "SA1 centres every input point in input order (the original's FPS-order quirk fixed)",
        "reconstruction loss: PU-GAN's approximate EMD (approxmatch, Euclidean cost), not the "
        "auction EMD on squared coordinates; repulsion on the 4 nearest points (no 20-sample "
        "ball); Adam weight decay 1e-5 as the L2 regulariser",
        "trained about an hour on CPU (a few epochs of CGAL catalogue patches), the paper 120 "
        "epochs on its own mesh set",
        "inference by the PU-GAN patch protocol (pcbench torchscript_upsampler), not the whole "
        "model on the whole shape"],
    "pu_gan": [
        "patch of P = 128 input points, r' = r = 4: no more_up x6 copies and final FPS (the "
        "paper: 256 points, x6 then FPS to x4)",
        "phase A (G alone: EMD + uniform + repulsion) then phase B with D (LSGAN), one G step "
        "per D step (the paper: 2), constant learning rates, about an hour on CPU (the paper: "
        "101 epochs on a GPU)",
        "repulsion on the 4 nearest points (no 20-sample ball)",
        "CGAL catalogue meshes for training (not the PU-GAN set); patches = nearest points of "
        "FPS seeds on an 8192-point Poisson-disk sample (not geodesic patches)"],
    "gpu_gan": [
        "discriminator reconstructed from papers/001's description (sizes ours: E 3-32-64 + "
        "global, FPS pooling 512 -> 128 with max over 8 NN, 3 dense graph convolutions of "
        "growth 64 with kNN 8 and the neighbours' mean (Eq. 3 sums), 320-64-1, mean): label "
        "'GPU-GAN-D (reconstructed)'",
        "generator = the PU-GAN generator of models/pu_gan's configuration (P 128, r' = r = 4), "
        "sharing its phase A",
        "losses: 100 (PU-GAN's CD + approximate EMD), 20 x the paper's uniform loss (balls "
        "looked for among the 32 points nearest each seed), LSGAN with 1/2 factors, no "
        "repulsion; one G step per D step; constant learning rates; about an hour on CPU",
        "CGAL catalogue meshes for training (not the 120 PU-GAN meshes + 3 blades)"],
}


def export(g, name, args, history, run_info, train, val, data_s, log):
    os.makedirs(args.out, exist_ok=True)
    g.eval()
    frozen = torch.jit.freeze(torch.jit.script(g))
    last = history["val"][-1]
    tail = [h for h in history["train"] if h.get("phase") in ("train", "B")][-50:]
    training = {"dataset": train["info"], "validation": val["info"],
                "data_hash": train["info"]["sha256"], "seed": args.seed,
                "batch": args.batch, "lr": args.lr, "weight_decay": args.weight_decay,
                "final_train_loss": sum(h["loss"] for h in tail) / max(1, len(tail)),
                "final_val_cd": last["cd"], "final_val_emd": last["emd"],
                "data_s": round(data_s, 1), "commit": history.get("commit", args.commit),
                "command": args.command,
                "threads": args.threads}
    training.update(run_info)
    if name in ("pu_gan", "gpu_gan"):
        training["lr_d"] = args.lr_d
    training["patches_per_s"] = round(
        (run_info["iters"] + run_info.get("phase_a_iters", 0)) * args.batch /
        max(1e-9, run_info["wall_s"] + run_info.get("phase_a_wall_s", 0.0)), 2)
    meta = {
        "contract": "pcbench-learned/1", "kind": "upsampler", "name": name,
        "torch_version": torch.__version__,
        "inputs": {"patch": f"[B,P,3] float32, P = {args.patch_points} (unit-sphere patch)"},
        "outputs": {"points": f"[B,{args.ratio}P,3] float32 (unit-sphere patch frame)"},
        "features": [], "frame": "unit_sphere_patch", "units": "patch_radius",
        "up_ratio": args.ratio,
        "preprocess": {"points": args.patch_points, "seeds_ratio": 3},
        "training": training, "deviations": DEVIATIONS[name],
    }
    path = os.path.join(args.out, name + ".pt")
    torch.jit.save(frozen, path + ".tmp", _extra_files={"pcbench.json": json.dumps(meta)})
    os.replace(path + ".tmp", path)
    with open(os.path.join(args.out, "history.json"), "w") as f:
        json.dump(history, f)
    from learned.usip.train import plot
    plot(history, os.path.join(args.out, "loss.png"), f"{TITLES[name]} training",
         "training loss (weighted sum)", "validation: 100 x EMD (held-out meshes)")
    from learned.upsampling.card import write_card
    write_card(args.out, name)
    log(f"exported {path} ({run_info['iters']} iterations, {run_info['wall_s'] / 60:.1f} min)")


def main(name):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    add_args(ap, name)
    args = ap.parse_args()
    args.commit = trainer.git_commit()
    # The card's command: without the folder options (the model goes to models/NAME).
    args.command = trainer.retrain_command(
        name, sys.argv[1:], drop=("--pcbench", "--data", "--work", "--out", "--pretrain-work"))
    log = trainer.logger(args.work)
    torch.set_num_threads(args.threads)
    train, val, data_s = load_data(args, log)
    torch.set_num_threads(args.threads)
    used = updata.used_meshes(args.pcbench)
    for m in updata.TRAIN_MESHES + updata.VALIDATION_MESHES:
        if m in used:
            sys.exit(f"train: mesh {m} is used by a manifest under experiments/ or a generator "
                     "default (learned/upsampling/data.py)")
    data = (train, validation_batches(val, args))
    if name == "pu_net":
        g, history, info = train_pu_net(args, data, log)
    elif name == "mpu":
        g, history, info = train_mpu(args, data, log)
    else:
        g, history, info = train_gan(args, name, data, log)
    export(g, name, args, history, info, train, val, data_s, log)
