"""Trains the USIP detector on harness-made street scans and exports it as a TorchScript model
with its card (models/usip/). Run through `scripts/train usip` (builds pcbench first).

Resumable: a checkpoint every --checkpoint-every iterations in --work; a rerun with the same
settings continues from it. Progress (losses, s/iteration, ETA) goes to stdout and --work/log.txt.
"""
import argparse
import json
import math
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, ROOT)

import torch  # noqa: E402

from learned.common import trainer  # noqa: E402
from learned.common.prims import farthest_point_sample, nearest  # noqa: E402
from learned.usip import data as usip_data  # noqa: E402
from learned.usip.card import write_card  # noqa: E402
from learned.usip.losses import point_to_point, probabilistic_chamfer  # noqa: E402
from learned.usip.model import UsipDetector  # noqa: E402


# Per dataset kind (learned/usip/data.py KINDS): the defaults of the data options, the length
# scale (jitter, translation and the validation eps are the street's times it: the evaluation
# manifests scale their radii alike), the rotation the pairs get, the model folder.
KIND_DEFAULTS = {
    "street": dict(points=8192, normal_radius=0.9, leaf=0.3, scans=40, val_scans=20, scale=1.0,
                   rotation="z", iters=800),
    "room": dict(points=8192, normal_radius=0.09, leaf=0.03, scans=40, val_scans=20, scale=0.1,
                 rotation="y", iters=800),
    "objects": dict(points=4096, normal_radius=0.135, leaf=0.0, scans=8, val_scans=4,
                    scale=0.15, rotation="so3", iters=1500),
}
MODEL_FOLDER = {"street": "usip", "room": "usip_room", "objects": "usip_objects"}


def rot_z(theta):
    c, s = torch.cos(theta), torch.sin(theta)
    z, o = torch.zeros_like(c), torch.ones_like(c)
    return torch.stack([c, -s, z, s, c, z, z, z, o], -1).reshape(-1, 3, 3)


def rot_y(theta):
    c, s = torch.cos(theta), torch.sin(theta)
    z, o = torch.zeros_like(c), torch.ones_like(c)
    return torch.stack([c, z, s, z, o, z, -s, z, c], -1).reshape(-1, 3, 3)


def rot_uniform(n, gen):
    """n rotations uniform on SO(3) (normalised Gaussian quaternions)."""
    q = torch.randn(n, 4, generator=gen)
    w, x, y, z = (q / q.norm(dim=1, keepdim=True)).unbind(1)
    return torch.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
                        2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                        2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
                       -1).reshape(n, 3, 3)


def random_rotation(kind, n, gen):
    if kind == "so3":
        return rot_uniform(n, gen)
    theta = torch.rand(n, generator=gen) * 2 * math.pi
    return rot_z(theta) if kind == "z" else rot_y(theta)


def clipped_noise(shape, std, clip, gen):
    return (torch.randn(shape, generator=gen) * std).clamp(-clip, clip)


def make_nodes(xyz, m, subset, gen):
    """FPS of m nodes over a random `subset` fraction of each cloud, from a random start (the
    random permutation makes index 0 a random point)."""
    b, n, _ = xyz.shape
    k = max(m, int(round(subset * n)))
    perm = torch.stack([torch.randperm(n, generator=gen)[:k] for _ in range(b)])
    sub = torch.gather(xyz, 1, perm.unsqueeze(-1).expand(b, k, 3))
    idx = farthest_point_sample(sub, m)
    return torch.gather(sub, 1, idx.unsqueeze(-1).expand(b, m, 3))


def sample_batch(d, pairs, args, gen):
    """A batch of training pairs (USIP's protocol, docs/learned_brief.md §2.3): two independent random
    N-point subsets of one scan, the same rotation (about z, about y, or uniform: args.rotation)
    and scale for both, then a random pose (such a rotation, translation U(-0.5, 0.5)^3 m) for the
    second, per-cloud jitter of points (N(0, 0.04) clipped at 0.12 m), features (N(0, 0.01)
    clipped at 0.05) and nodes; lengths times args.scale. Returns the clouds stacked
    [src..., dst...] and the true pose dst <- src."""
    scans = torch.randint(len(d["xyz"]), (pairs,), generator=gen).tolist()
    xs, fs = [], []
    for _ in range(2):
        for s in scans:
            idx = usip_data.subset_indices(len(d["xyz"][s]), args.points, gen)
            xs.append(d["xyz"][s][idx])
            fs.append(d["feat"][s][idx])
    xyz, feat = torch.stack(xs), torch.stack(fs)
    r0 = random_rotation(args.rotation, pairs, gen).repeat(2, 1, 1)
    scale = (0.9 + 0.2 * torch.rand(pairs, generator=gen)).repeat(2).reshape(-1, 1, 1)
    r1 = random_rotation(args.rotation, pairs, gen)
    t1 = (torch.rand(pairs, 1, 3, generator=gen) - 0.5) * args.scale
    u = args.scale
    xyz = scale * xyz @ r0.transpose(1, 2)
    feat[:, :, :3] = feat[:, :, :3] @ r0.transpose(1, 2)
    xyz[pairs:] = xyz[pairs:] @ r1.transpose(1, 2) + t1
    feat[pairs:, :, :3] = feat[pairs:, :, :3] @ r1.transpose(1, 2)
    nodes = make_nodes(xyz, args.nodes, args.node_subset, gen)
    xyz = xyz + clipped_noise(xyz.shape, 0.04 * u, 0.12 * u, gen)
    feat = feat + clipped_noise(feat.shape, 0.01, 0.05, gen)
    nodes = nodes + clipped_noise(nodes.shape, 0.04 * u, 0.12 * u, gen)
    return xyz, feat, nodes, r1, t1


def losses(model, batch, lam):
    xyz, feat, nodes, r1, t1 = batch
    pairs = r1.shape[0]
    kp, sigma = model(xyz, feat, nodes)
    kp_src_in_dst = kp[:pairs] @ r1.transpose(1, 2) + t1
    lc = probabilistic_chamfer(kp_src_in_dst, sigma[:pairs], kp[pairs:], sigma[pairs:])
    lp = point_to_point(kp[:pairs], xyz[:pairs]) + point_to_point(kp[pairs:], xyz[pairs:])
    return lc + lam * lp, lc, lp, kp, sigma


def repeatability(kp, sigma, r1, t1, k, eps):
    """Share of the k smallest-σ source keypoints whose nearest k smallest-σ destination
    keypoint, after the true pose, is closer than eps (the relative repeatability)."""
    pairs = r1.shape[0]
    top_s = torch.topk(sigma[:pairs], k, largest=False)[1]
    top_d = torch.topk(sigma[pairs:], k, largest=False)[1]
    src = torch.gather(kp[:pairs], 1, top_s.unsqueeze(-1).expand(pairs, k, 3))
    dst = torch.gather(kp[pairs:], 1, top_d.unsqueeze(-1).expand(pairs, k, 3))
    d, _ = nearest(src @ r1.transpose(1, 2) + t1, dst)
    return (d < eps).float().mean().item()


def plot(history, path, title="USIP detector training", ylabel="L_c + λ L_p",
         val_label="validation loss (held-out street)"):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    it = [h.get("step", h["iter"]) for h in history["train"]]
    loss = [h["loss"] for h in history["train"]]
    w = 20
    smooth = [sum(loss[max(0, i - w + 1):i + 1]) / len(loss[max(0, i - w + 1):i + 1])
              for i in range(len(loss))]
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(it, loss, color="0.8", lw=0.6, label="training loss (per iteration)")
    ax.plot(it, smooth, color="C0", label=f"training loss ({w}-iteration mean)")
    ax.plot([h.get("step", h["iter"]) for h in history["val"]],
            [h["loss"] for h in history["val"]], "o-",
            color="C1", label=val_label)
    ax.set_xlabel("iteration")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kind", choices=sorted(KIND_DEFAULTS), default="street",
                    help="dataset kind to train on (learned/usip/data.py KINDS): street "
                         "(lidar_street, models/usip), room (room_scan, models/usip_room) or "
                         "objects (object_pairs samples, models/usip_objects); it sets the "
                         "defaults of --points --normal-radius --leaf --scans --val-scans "
                         "--scale --rotation --iters --out --work")
    ap.add_argument("--out", default=None,
                    help="model folder to write: usip.pt, README.md (card), loss.png, "
                         "history.json (default models/usip, models/usip_room or "
                         "models/usip_objects by --kind)")
    ap.add_argument("--work", default=None,
                    help="data cache, checkpoints and log (default build/train/<model folder>)")
    ap.add_argument("--scale", type=float,
                    help="length scale of the kind: jitter, pose translation and the validation "
                         "eps are the street's (0.04 m, 0.5 m, 0.5 m) times it (street 1, room "
                         "0.1, objects 0.15)")
    ap.add_argument("--rotation", choices=["z", "y", "so3"],
                    help="rotation of the augmentation and of the pair pose: about z (street), "
                         "about the camera's y (room), uniform (objects)")
    ap.add_argument("--pairs", type=int, default=4, help="pairs per batch (BN sees 2x)")
    ap.add_argument("--lam", type=float, default=0.01,
                    help="point-to-point weight λ (default 0.01: the paper's KITTI value, and the "
                         "best of the λ sweep on the validation street, models/usip_lambda_*)")
    ap.add_argument("--points", type=int, help="points per cloud N (street, room 8192; objects "
                    "4096: the evaluation's cloud size)")
    ap.add_argument("--nodes", type=int, default=256, help="nodes per cloud M")
    ap.add_argument("--node-subset", type=float, default=0.25,
                    help="nodes are FPS over this random fraction of the N points")
    trainer.add_common_args(ap, iters=800)
    kind = ap.parse_known_args()[0].kind
    ap.set_defaults(**KIND_DEFAULTS[kind],
                    out=os.path.join(ROOT, "models", MODEL_FOLDER[kind]),
                    work=os.path.join(ROOT, "build", "train", MODEL_FOLDER[kind]))
    args = ap.parse_args()
    args.min_points = args.points  # a batch stacks clouds of exactly N points
    args.commit = trainer.git_commit()  # the code being trained (before HEAD moves)
    # The command that regenerates this model (the card prints it): the options as given.
    args.command = trainer.retrain_command("usip", sys.argv[1:])
    log = trainer.logger(args.work)
    train, val, data_s = trainer.load_data(args, log)
    vgen = torch.Generator().manual_seed(args.seed + 2000)
    val_batches = [sample_batch(val, 4, args, vgen) for _ in range(args.val_pairs // 4)]

    torch.manual_seed(args.seed)
    model = UsipDetector()
    opt = torch.optim.Adam(model.parameters(), lr=args.lr, betas=(0.9, 0.999))
    gen = torch.Generator().manual_seed(args.seed)
    ckpt = trainer.Checkpoint(args)
    history, start, train_s = ckpt.resume(model, opt, gen, log)

    def validate(it):
        model.eval()
        with torch.no_grad():
            vals = [losses(model, b, args.lam) for b in val_batches]
            rep = sum(repeatability(v[3], v[4], b[3], b[4], min(128, args.nodes),
                                    0.5 * args.scale)
                      for v, b in zip(vals, val_batches)) / len(vals)
        model.train()
        entry = {"iter": it, "loss": sum(v[0].item() for v in vals) / len(vals),
                 "lc": sum(v[1].item() for v in vals) / len(vals),
                 "lp": sum(v[2].item() for v in vals) / len(vals), "rep128": rep}
        history["val"].append(entry)
        log(f"validation at {it}: loss {entry['loss']:.4f} (Lc {entry['lc']:.4f}, "
            f"Lp {entry['lp']:.4f}), repeatability@128 ({0.5 * args.scale:g} m) {rep:.3f}")

    if start == 0:
        validate(0)
    model.train()
    stopped_early = False
    it = start
    for it in range(start + 1, args.iters + 1):
        lr = trainer.learning_rate(args, it)
        for g in opt.param_groups:
            g["lr"] = lr
        t0 = time.time()
        batch = sample_batch(train, args.pairs, args, gen)
        loss, lc, lp, _, sigma = losses(model, batch, args.lam)
        opt.zero_grad()
        loss.backward()
        opt.step()
        dt = time.time() - t0
        train_s += dt
        history["train"].append({"iter": it, "loss": loss.item(), "lc": lc.item(),
                                 "lp": lp.item(), "sigma_mean": sigma.mean().item(), "s": dt})
        if it % 10 == 0:
            rate = train_s / it
            log(f"iter {it}/{args.iters} loss {loss.item():.4f} (Lc {lc.item():.4f}, "
                f"Lp {lp.item():.4f}) σ mean {sigma.mean().item():.3f} lr {lr:g} "
                f"{dt:.2f} s/iter, ETA {(args.iters - it) * rate / 60:.1f} min")
        stopped_early = trainer.end_of_iteration(args, it, train_s, history, validate,
                                                 lambda: ckpt.save(model, opt, gen, history, it,
                                                                   train_s), log)
        if stopped_early:
            break
    ckpt.save(model, opt, gen, history, it, train_s)
    export(model, args, history, train, val, it, stopped_early, train_s, data_s, log)


def deviations(args):
    paper_data = {"street": "simulated lidar_street scans (reserved layout seeds), not "
                            "KITTI/Oxford",
                  "room": "simulated room_scan views (reserved layout seeds), not 3DMatch/Redwood",
                  "objects": "object_pairs samples of 33 CGAL catalogue meshes, not ModelNet40"}
    return [
        "smaller network than the paper (c1 64, F2 256, point_k 32, node_k 8; 0.3 M "
        "parameters against 1.2 M)",
        f"N {args.points}, M {args.nodes} (the paper: 16384, 512 for its scenes), kNN grouping "
        "(the paper's KITTI variant groups by ball)",
        f"trained on {paper_data[args.kind]}",
    ] + (["features on the 8192-point sample the subsets come from (the evaluation computes "
          "them on its 4096-point cloud: normals alike, neighbourhoods twice as dense)"]
         if args.kind == "objects" else []) + [
        f"features: radius-PCA normals and curvature (r {args.normal_radius:g} m) of the whole "
        "cloud, given at the N subset points",
        f"lambda {args.lam:g} (the paper's KITTI default is 0.01; its Oxford run used 1)"]


def export(model, args, history, train, val, iters, stopped_early, train_s, data_s, log):
    os.makedirs(args.out, exist_ok=True)
    model.eval()
    frozen = torch.jit.freeze(torch.jit.script(model))
    last = history["val"][-1]
    tail = history["train"][-50:]
    meta = {
        "contract": "pcbench-learned/1", "kind": "detector", "name": "usip",
        "torch_version": torch.__version__,
        "inputs": {"xyz": "[1,N,3] float32", "feat": "[1,N,4] float32",
                   "nodes": "[1,M,3] float32"},
        "outputs": {"kp": "[1,M,3] float32", "score": "[1,M] float32, sigma (m)"},
        "features": ["nx", "ny", "nz", "curv"], "score_order": "ascending",
        "frame": "sensor", "units": "m",
        "preprocess": {"points": args.points, "nodes": args.nodes,
                       "node_subset": args.node_subset, "normal_radius_m": args.normal_radius},
        "training": {"dataset": train["info"], "validation": val["info"],
                     "data_hash": train["info"]["sha256"], "seed": args.seed, "iters": iters,
                     "pairs_per_batch": args.pairs, "lr": args.lr, "lambda": args.lam,
                     "wall_s": round(train_s, 1), "data_s": round(data_s, 1),
                     "final_train_loss": sum(h["loss"] for h in tail) / len(tail),
                     "final_val_loss": last["loss"], "final_val_rep128": last["rep128"],
                     "stopped_early": stopped_early, "commit": args.commit,
                     "command": args.command, "threads": args.threads, "kind": args.kind,
                     "scale": args.scale, "rotation": args.rotation},
        "deviations": deviations(args),
    }
    path = os.path.join(args.out, "usip.pt")
    torch.jit.save(frozen, path + ".tmp", _extra_files={"pcbench.json": json.dumps(meta)})
    os.replace(path + ".tmp", path)
    with open(os.path.join(args.out, "history.json"), "w") as f:
        json.dump(history, f)
    plot(history, os.path.join(args.out, "loss.png"))
    write_card(args.out)
    log(f"exported {path} ({iters} iterations, {train_s / 60:.1f} min)")


if __name__ == "__main__":
    main()
