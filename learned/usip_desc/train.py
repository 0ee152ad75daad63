"""Trains the reconstructed USIP descriptor ("Our Desc.", papers/002 supplement §D) with the
σ-weighted triplet loss and strong supervision from the training pairs' true poses, on the
keypoints of the trained USIP detector (--keypoints usip, "Desc. w. USIP") or on random
keypoints with w = 1 (--keypoints random, "Desc. w. RS"), and exports the TorchScript model
with its card. Run through `scripts/train usip_desc` (and `scripts/train usip_desc --keypoints
random --out models/usip_desc_rs`). Resumable like learned/usip/train.py.
"""
import argparse
import hashlib
import json
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, ROOT)

import torch  # noqa: E402

from learned.usip import data as usip_data  # noqa: E402
from learned.common import trainer  # noqa: E402
from learned.usip.train import make_nodes, rot_z  # noqa: E402
from learned.usip_desc.losses import pick_pairs, saliency_weights, weighted_triplet  # noqa: E402
from learned.usip_desc.model import UsipDescriptor  # noqa: E402


def load_detector(path):
    extra = {"pcbench.json": ""}
    model = torch.jit.load(path, _extra_files=extra)
    return model, json.loads(extra["pcbench.json"])


def detect(data, args, gen, log):
    """Per scan, `draws` keypoint sets [draws,K,3] and their σ [draws,K]: the USIP detector with
    the C++ adapter's preprocessing (random N-point subset, nodes by FPS over a random subset
    from a random start), or K random points of the scan with σ = 0 (w = 1)."""
    kps, sigmas = [], []
    if args.keypoints == "usip":
        det, meta = load_detector(args.detector)
        pre = meta["preprocess"]
    with torch.no_grad():
        for s, (xyz, feat) in enumerate(zip(data["xyz"], data["feat"])):
            ks, ss = [], []
            for _ in range(args.draws):
                if args.keypoints == "usip":
                    idx = usip_data.subset_indices(len(xyz), pre["points"], gen)
                    x, f = xyz[idx].unsqueeze(0), feat[idx].unsqueeze(0)
                    nodes = make_nodes(x, pre["nodes"], pre["node_subset"], gen)
                    kp, sigma = det(x, f, nodes)
                    order = torch.argsort(sigma[0])[:args.kp]
                    ks.append(kp[0, order])
                    ss.append(sigma[0, order])
                else:
                    ks.append(xyz[torch.randperm(len(xyz), generator=gen)[:args.kp]])
                    ss.append(torch.zeros(args.kp))
            kps.append(torch.stack(ks))
            sigmas.append(torch.stack(ss))
            if (s + 1) % 60 == 0 or s + 1 == len(data["xyz"]):
                log(f"keypoints: {s + 1}/{len(data['xyz'])} scans")
    return kps, sigmas


def make_pairs(data, max_distance):
    """(i, j) of every two scans of one street closer than max_distance (both orders)."""
    out = []
    for i in range(len(data["xyz"])):
        for j in range(len(data["xyz"])):
            if i != j and data["streets"][i] == data["streets"][j]:
                d = (data["poses"][i][:3, 3] - data["poses"][j][:3, 3]).norm()
                if d <= max_distance:
                    out.append((i, j))
    return out


def pair_sample(data, kps, sigmas, pair, gen, rotate=True):
    """One training pair: both clouds turned by their own random rotation about z (points,
    normals and keypoints), and the true pose X' <- X after it."""
    i, j = pair
    parts = []
    for s in (i, j):
        r = rot_z(torch.rand(1, generator=gen) * 6.283185307179586)[0] if rotate else torch.eye(3)
        d = int(torch.randint(kps[s].shape[0], (1,), generator=gen))
        xyz = data["xyz"][s] @ r.t()
        feat = data["feat"][s].clone()
        feat[:, :3] = feat[:, :3] @ r.t()
        parts.append((xyz, feat, kps[s][d] @ r.t(), sigmas[s][d], r.double()))
    (xa, fa, ka, sa, ra), (xb, fb, kb, sb, rb) = parts
    t_ji = torch.linalg.inv(data["poses"][j]) @ data["poses"][i]
    rot = rb @ t_ji[:3, :3] @ ra.t()
    trans = rb @ t_ji[:3, 3]
    return xa, fa, ka, sa, xb, fb, kb, sb, rot.float(), trans.float()


def pair_loss(model, sample, args, gen, weighted):
    xa, fa, ka, sa, xb, fb, kb, sb, rot, trans = sample
    da = model(xa.unsqueeze(0), fa.unsqueeze(0), ka.unsqueeze(0))
    db = model(xb.unsqueeze(0), fb.unsqueeze(0), kb.unsqueeze(0))
    ka_in_b = (ka @ rot.t() + trans).unsqueeze(0)
    pos, neg, valid = pick_pairs(ka_in_b, kb.unsqueeze(0), args.rho, gen)
    w = saliency_weights(sa.unsqueeze(0), args.xi) if weighted else torch.ones_like(
        sa.unsqueeze(0))
    loss = weighted_triplet(da, db, pos, neg, valid, w, args.gamma)
    # matching: a valid anchor whose nearest descriptor of X' is its positive
    nn_idx = torch.cdist(da, db).argmin(-1)
    hits = ((nn_idx == pos) & valid).float().sum()
    return loss, hits, valid.float().sum()


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--keypoints", choices=["usip", "random"], default="usip",
                    help="train on USIP keypoints with σ weights, or random ones with w = 1")
    ap.add_argument("--detector", default=os.path.join(ROOT, "models", "usip", "usip.pt"),
                    help="the USIP model giving the keypoints (--keypoints usip)")
    ap.add_argument("--out", default=None, help="model folder (default models/usip_desc, "
                    "models/usip_desc_rs with --keypoints random)")
    ap.add_argument("--work", default=None, help="data cache, checkpoints, log (default "
                    "build/train/<out folder name>)")
    ap.add_argument("--pairs", type=int, default=2, help="pairs per iteration")
    ap.add_argument("--kp", type=int, default=256, help="keypoints per cloud")
    ap.add_argument("--draws", type=int, default=2, help="keypoint sets per scan")
    ap.add_argument("--samples", type=int, default=64, help="points per ball L")
    ap.add_argument("--radius", type=float, default=2.0, help="ball radius r (m)")
    ap.add_argument("--dim", type=int, default=32, help="descriptor length")
    ap.add_argument("--gamma", type=float, default=0.2, help="triplet margin γ")
    ap.add_argument("--rho", type=float, default=0.5, help="positive keypoint distance ρ (m)")
    ap.add_argument("--xi-quantile", type=float, default=0.9,
                    help="ξ (σ upper bound of Eq. 2) = this quantile of the training "
                         "keypoints' σ (--keypoints usip)")
    ap.add_argument("--pair-distance", type=float, default=10.0,
                    help="training pairs: scans of one street closer than this (m)")
    ap.add_argument("--points", type=int, default=16384,
                    help="the adapter's `points` (clouds up to this size are used whole)")
    trainer.add_common_args(ap, iters=1200)
    args = ap.parse_args()
    args.commit = trainer.git_commit()
    # The detector's content is a setting: a checkpoint trained on another detector's keypoints
    # does not resume.
    args.detector_sha256 = hashlib.sha256(open(args.detector, "rb").read()).hexdigest() \
        if args.keypoints == "usip" else ""
    name = "usip_desc" if args.keypoints == "usip" else "usip_desc_rs"
    args.out = args.out or os.path.join(ROOT, "models", name)
    args.work = args.work or os.path.join(ROOT, "build", "train", os.path.basename(args.out))
    log = trainer.logger(args.work)
    train, val, data_s = trainer.load_data(args, log)
    t_kp = time.time()
    for d in (train, val):
        if max(len(x) for x in d["xyz"]) > args.points:
            sys.exit("train: a scan has more points than --points; the trainer uses clouds whole")
    gen = torch.Generator().manual_seed(args.seed)
    kps, sigmas = detect(train, args, gen, log)
    vkps, vsigmas = detect(val, args, torch.Generator().manual_seed(args.seed + 1000), log)
    all_sigma = torch.cat([s.reshape(-1) for s in sigmas])
    args.xi = float(torch.quantile(all_sigma, args.xi_quantile)) if args.keypoints == "usip" \
        else float("inf")
    weighted = args.keypoints == "usip"
    data_s += time.time() - t_kp
    log(f"ξ = {args.xi:.4f} (σ quantile {args.xi_quantile} of the training keypoints)"
        if weighted else "random keypoints, w = 1")
    pairs = make_pairs(train, args.pair_distance)
    vpairs = make_pairs(val, args.pair_distance)
    if not pairs or not vpairs:
        sys.exit(f"train: {len(pairs)} training and {len(vpairs)} validation pairs: use more "
                 "--scans / --val-scans (two scans of one street closer than --pair-distance)")
    vgen = torch.Generator().manual_seed(args.seed + 2000)
    vchoice = torch.randperm(len(vpairs), generator=vgen)[:args.val_pairs].tolist()
    val_samples = [pair_sample(val, vkps, vsigmas, vpairs[k], vgen) for k in vchoice]
    log(f"{len(pairs)} training pairs, {len(vpairs)} validation pairs")

    torch.manual_seed(args.seed)
    model = UsipDescriptor(samples=args.samples, radius=args.radius, dim=args.dim)
    opt = torch.optim.Adam(model.parameters(), lr=args.lr)
    ckpt = trainer.Checkpoint(args)
    history, start, train_s = ckpt.resume(model, opt, gen, log)

    def validate(it):
        model.eval()
        vg = torch.Generator().manual_seed(args.seed + 3000)
        with torch.no_grad():
            res = [pair_loss(model, s, args, vg, weighted) for s in val_samples]
        model.train()
        entry = {"iter": it, "loss": sum(float(r[0]) for r in res) / len(res),
                 "match": float(sum(r[1] for r in res) / max(1.0, float(sum(r[2] for r in res))))}
        history["val"].append(entry)
        log(f"validation at {it}: loss {entry['loss']:.4f}, nearest-descriptor match of "
            f"repeatable keypoints {entry['match']:.3f}")

    if start == 0:
        validate(0)
    model.train()
    stopped_early, it = False, start
    for it in range(start + 1, args.iters + 1):
        lr = trainer.learning_rate(args, it)
        for g in opt.param_groups:
            g["lr"] = lr
        t0 = time.time()
        opt.zero_grad()
        total, hits, valid = 0.0, 0.0, 0.0
        for _ in range(args.pairs):
            k = int(torch.randint(len(pairs), (1,), generator=gen))
            loss, h, v = pair_loss(model, pair_sample(train, kps, sigmas, pairs[k], gen), args,
                                   gen, weighted)
            (loss / args.pairs).backward()
            total, hits, valid = total + float(loss) / args.pairs, hits + float(h), valid + float(v)
        opt.step()
        dt = time.time() - t0
        train_s += dt
        history["train"].append({"iter": it, "loss": total, "match": hits / max(valid, 1.0),
                                 "s": dt})
        if it % 10 == 0:
            log(f"iter {it}/{args.iters} loss {total:.4f} match {hits / max(valid, 1):.3f} "
                f"lr {lr:g} {dt:.2f} s/iter, ETA {(args.iters - it) * train_s / it / 60:.1f} min")
        stopped_early = trainer.end_of_iteration(args, it, train_s, history, validate,
                                                 lambda: ckpt.save(model, opt, gen, history, it,
                                                                   train_s), log)
        if stopped_early:
            break
    ckpt.save(model, opt, gen, history, it, train_s)
    export(model, args, name, history, train, val, it, stopped_early, train_s, data_s, log)


def export(model, args, name, history, train, val, iters, stopped_early, train_s, data_s, log):
    from learned.usip.train import plot
    from learned.usip_desc.card import write_card
    os.makedirs(args.out, exist_ok=True)
    model.eval()
    frozen = torch.jit.freeze(torch.jit.script(model))
    tail = history["train"][-50:]
    meta = {
        "contract": "pcbench-learned/1", "kind": "descriptor", "name": name,
        "torch_version": torch.__version__,
        "inputs": {"xyz": "[1,N,3] float32", "feat": "[1,N,4] float32", "kp": "[1,K,3] float32"},
        "outputs": {"desc": f"[1,K,{args.dim}] float32, L2-normalised"},
        "dim": args.dim, "features": ["nx", "ny", "nz", "curv"], "frame": "sensor", "units": "m",
        "preprocess": {"points": args.points, "normal_radius_m": args.normal_radius},
        "training": {"dataset": train["info"], "validation": val["info"],
                     "data_hash": train["info"]["sha256"], "seed": args.seed, "iters": iters,
                     "pairs_per_iteration": args.pairs, "lr": args.lr,
                     "keypoints": args.keypoints,
                     "detector": os.path.relpath(args.detector, ROOT)
                     if args.keypoints == "usip" else None,
                     "detector_sha256": args.detector_sha256 or None,
                     "radius_m": args.radius, "samples": args.samples, "gamma": args.gamma,
                     "rho_m": args.rho, "xi": args.xi if args.keypoints == "usip" else None,
                     "xi_quantile": args.xi_quantile if args.keypoints == "usip" else None,
                     "kp_per_cloud": args.kp, "pair_distance_m": args.pair_distance,
                     "wall_s": round(train_s, 1), "data_s": round(data_s, 1),
                     "final_train_loss": sum(h["loss"] for h in tail) / len(tail),
                     "final_val_loss": history["val"][-1]["loss"],
                     "final_val_match": history["val"][-1]["match"],
                     "stopped_early": stopped_early, "commit": args.commit},
        "deviations": [
            "reconstructed: the paper's layers are in a figure our copy lacks; a "
            "3DFeat-Net-style PointNet on the ball with a geometric azimuth frame instead of "
            "3DFeat-Net's learned orientation",
            "strong supervision from the simulated pairs' true poses (Eq. 3); the paper used "
            "weak supervision (Eq. 1) on KITTI/Oxford",
            "trained on simulated lidar_street scans (reserved layout seeds)"],
    }
    path = os.path.join(args.out, name + ".pt")
    torch.jit.save(frozen, path + ".tmp", _extra_files={"pcbench.json": json.dumps(meta)})
    os.replace(path + ".tmp", path)
    with open(os.path.join(args.out, "history.json"), "w") as f:
        json.dump(history, f)
    plot(history, os.path.join(args.out, "loss.png"), f"{name} training", "weighted triplet loss")
    write_card(args.out, name)
    log(f"exported {path} ({iters} iterations, {train_s / 60:.1f} min)")


if __name__ == "__main__":
    main()
