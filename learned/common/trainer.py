"""What the trainers under learned/ share: their common options, the log, the reserved-seed
check, the harness-made data, the learning-rate schedule, resumable checkpoints, the commit."""
import os
import subprocess
import sys
import time

import torch

from learned.usip import data as usip_data

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def add_common_args(ap, iters):
    """The options every trainer has (data, validation, checkpoints, seed, threads, time cap)."""
    ap.add_argument("--pcbench", default=os.path.join(ROOT, "build", "pcbench"),
                    help="the pcbench binary that makes the data (default build/pcbench)")
    ap.add_argument("--iters", type=int, default=iters, help="training iterations")
    ap.add_argument("--lr", type=float, default=1e-3, help="Adam learning rate (halved at 50%% "
                    "and 75%% of the iterations)")
    ap.add_argument("--normal-radius", type=float, default=0.9, help="feature radius (m)")
    ap.add_argument("--leaf", type=float, default=0.3, help="voxel grid of the scans (m)")
    ap.add_argument("--scans", type=int, default=40, help="scans per training street")
    ap.add_argument("--val-scans", type=int, default=20, help="scans of the validation street")
    ap.add_argument("--train-seeds", default="",
                    help="comma-separated layout seeds to train on (reserved range 9000-9999; "
                         "default " + ",".join(map(str, usip_data.TRAIN_SEEDS)) + "), or for "
                         "--kind objects meshes (default: learned/upsampling/data.py "
                         "TRAIN_MESHES)")
    ap.add_argument("--val-seeds", default="",
                    help="layout seeds of the validation street(s) or room(s) (default " +
                         ",".join(map(str, usip_data.VALIDATION_SEEDS)) + "), or for --kind "
                         "objects meshes (default VALIDATION_MESHES)")
    ap.add_argument("--val-pairs", type=int, default=16, help="validation pairs")
    ap.add_argument("--val-every", type=int, default=100, help="validate every N iterations")
    ap.add_argument("--checkpoint-every", type=int, default=25, help="checkpoint interval")
    ap.add_argument("--seed", type=int, default=1, help="seed of data subsets, init, batches")
    ap.add_argument("--threads", type=int, default=2, help="torch intra-op threads")
    ap.add_argument("--minutes", type=float, default=0,
                    help="stop (and export) after this much training time; 0 = no limit")


def git_commit():
    try:
        return subprocess.run(["git", "-C", ROOT, "rev-parse", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except Exception:  # noqa: BLE001 - not a git checkout
        return "unknown"


def retrain_command(name, argv, drop=("--pcbench", "--work", "--data", "--pretrain-work")):
    """`scripts/train NAME OPTIONS` for the card: argv without the options of `drop` and their
    values (the binary the script passes, the scratch folders: where things go while training,
    not what is trained)."""
    kept, skip = [], False
    for a in argv:
        if skip:
            skip = False
        elif a in drop:
            skip = True
        elif not a.startswith(tuple(o + "=" for o in drop)):
            kept.append(a)
    return " ".join(["scripts/train", name] + kept)


def logger(work):
    """A log function writing time-stamped lines to stdout and work/log.txt."""
    os.makedirs(work, exist_ok=True)
    logf = open(os.path.join(work, "log.txt"), "a")

    def log(msg):
        line = time.strftime("%H:%M:%S ") + msg
        print(line, flush=True)
        logf.write(line + "\n")
        logf.flush()
    return log


def data_groups(args, pcbench_check=True):
    """(training groups, validation groups) of args.kind: layout seeds (street, room; the
    reserved range only, never both) or meshes (objects: the upsamplers' training split, none
    that an experiment names)."""
    kind = getattr(args, "kind", "street")
    if kind == "objects":
        from learned.upsampling import data as up_data
        train = args.train_seeds.split(",") if args.train_seeds else up_data.TRAIN_MESHES
        val = args.val_seeds.split(",") if args.val_seeds else up_data.VALIDATION_MESHES
        if pcbench_check:
            used = up_data.used_meshes(args.pcbench) & set(train + val)
            if used:
                sys.exit(f"train: an experiment evaluates on mesh(es) {sorted(used)}")
    else:
        train = [int(s) for s in (args.train_seeds or
                                  ",".join(map(str, usip_data.TRAIN_SEEDS))).split(",")]
        val = [int(s) for s in (args.val_seeds or
                                ",".join(map(str, usip_data.VALIDATION_SEEDS))).split(",")]
        for s in train + val:
            if s not in usip_data.RESERVED_SEEDS:
                sys.exit(f"train: layout seed {s} is outside the reserved training range "
                         "9000-9999")
    if set(train) & set(val):
        sys.exit("train: a validation group is also a training group")
    return train, val


def load_data(args, log):
    """The training and validation clouds of args.kind (default street), made by the harness and
    cached in args.work; returns (train, val, seconds spent)."""
    train_groups, val_groups = data_groups(args)
    common = dict(pcbench=args.pcbench, normal_radius_m=args.normal_radius, leaf_m=args.leaf,
                  log=log, kind=getattr(args, "kind", "street"),
                  min_points=getattr(args, "min_points", 0))
    t0 = time.time()
    train = usip_data.load_or_build(os.path.join(args.work, "train.pt"), seeds=train_groups,
                                    scans=args.scans, **common)
    val = usip_data.load_or_build(os.path.join(args.work, "val.pt"), seeds=val_groups,
                                  scans=args.val_scans, **common)
    torch.set_num_threads(args.threads)
    return train, val, time.time() - t0


def learning_rate(args, it):
    """args.lr, halved after 50 % and again after 75 % of the iterations."""
    return args.lr * (0.5 if it > args.iters // 2 else 1.0) * \
        (0.5 if it > 3 * args.iters // 4 else 1.0)


class Checkpoint:
    """Resumable training state in args.work/checkpoint.pt, valid only for the same settings
    (every option but where to write, the time cap and the threads)."""

    def __init__(self, args):
        self.path = os.path.join(args.work, "checkpoint.pt")
        self.settings = {k: v for k, v in vars(args).items()
                         if k not in ("minutes", "checkpoint_every", "out", "work", "pcbench",
                                      "threads", "commit", "command")}
        self.commit = getattr(args, "commit", None)  # the code that trains (kept on resume)

    def resume(self, model, opt, gen, log):
        """(history, iteration, training seconds) to continue from, fresh when none fits."""
        if os.path.exists(self.path):
            c = torch.load(self.path)
            if c["settings"] == self.settings:
                model.load_state_dict(c["model"])
                opt.load_state_dict(c["opt"])
                gen.set_state(c["gen"])
                self.commit = c.get("commit")
                log(f"resumed at iteration {c['iter']} ({c['train_s'] / 60:.1f} min trained)")
                return c["history"], c["iter"], c["train_s"]
            log("checkpoint has other settings: starting again")
        return {"train": [], "val": []}, 0, 0.0

    def save(self, model, opt, gen, history, it, train_s):
        torch.save({"model": model.state_dict(), "opt": opt.state_dict(), "gen": gen.get_state(),
                    "history": history, "iter": it, "train_s": train_s,
                    "settings": self.settings, "commit": self.commit}, self.path + ".tmp")
        os.replace(self.path + ".tmp", self.path)


def end_of_iteration(args, it, train_s, history, validate, save, log):
    """Validates every args.val_every iterations and at the last, checkpoints every
    args.checkpoint_every; returns True (after a last validation) when the time cap is reached."""
    if it % args.val_every == 0 or it == args.iters:
        validate(it)
    if it % args.checkpoint_every == 0:
        save()
    if args.minutes and train_s > args.minutes * 60:
        log(f"stopping at iteration {it}: --minutes {args.minutes} reached")
        if history["val"][-1]["iter"] != it:
            validate(it)
        return True
    return False
