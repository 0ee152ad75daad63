"""Losses of the learned upsamplers (PU-Net, PU-GAN, GPU-GAN), written for pcbench from
docs/learned_brief.md §1, §6 and §7 (no code copied). Point sets are [B,N,3] tensors; every loss
returns a scalar averaged over the batch. Squared distances by hand (learned/common/prims.py),
square roots only of minima or of matched pairs, with +1e-12 against NaN gradients at 0.
"""
import math

import torch

from learned.common.prims import ball_query, farthest_point_sample, gather_points, \
    square_distance


@torch.no_grad()
def approx_match(a, b):
    """PU-GAN's `approxmatch` (the approximate EMD's soft assignment) of a [B,N,3] to b [B,M,3]:
    [B,N,M] weights, each row summing to about max(N,M)/N and each column to max(N,M)/M. Eleven
    levels j = 8 .. -2 with level = -4^j (0 at the last): weights exp(level d^2) times the
    column's remaining mass, each row scaled to its remaining mass, each column capped at its
    remaining mass, the consumed mass subtracted. No gradient flows through the match."""
    bsz, n, _ = a.shape
    m = b.shape[1]
    d2 = square_distance(a, b)
    left = torch.full((bsz, n), max(n, m) / n, dtype=a.dtype)
    right = torch.full((bsz, m), max(n, m) / m, dtype=a.dtype)
    match = torch.zeros(bsz, n, m, dtype=a.dtype)
    for j in range(8, -3, -1):
        level = 0.0 if j == -2 else -(4.0 ** j)
        w = torch.exp(level * d2) * right.unsqueeze(1)
        w = w * (left / (w.sum(2) + 1e-9)).unsqueeze(2)
        w = w * torch.clamp(right / (w.sum(1) + 1e-9), max=1.0).unsqueeze(1)
        left = (left - w.sum(2)).clamp_min(0.0)
        right = (right - w.sum(1)).clamp_min(0.0)
        match = match + w
    return match


def emd(pred, gt, radius=None):
    """Approximate Earth Mover's distance as PU-GAN codes it: sum over the approx_match weights of
    the Euclidean distance of each matched pair, divided by N (the mean transport distance of a
    point), then by the patch radius [B] when given; mean over the batch."""
    match = approx_match(pred, gt)
    dist = torch.sqrt(square_distance(pred, gt) + 1e-12)
    cost = (match * dist).sum((1, 2)) / pred.shape[1]
    if radius is not None:
        cost = cost / radius
    return cost.mean()


def chamfer(pred, gt, radius=None):
    """PU-GAN's Chamfer distance: 0.5 mean squared distance pred -> gt + 0.5 mean gt -> pred,
    divided by the patch radius [B] when given; mean over the batch."""
    d2 = square_distance(pred, gt)
    cost = 0.5 * d2.min(2)[0].mean(1) + 0.5 * d2.min(1)[0].mean(1)
    if radius is not None:
        cost = cost / radius
    return cost.mean()


def chamfer_3pu(pred, gt, threshold=None):
    """3PU's Chamfer distance: mean squared distance gt -> pred plus pred -> gt (no 1/2, no
    radius), with `threshold` the squared distances of each direction beyond threshold x their
    mean count 0 (3PU's guard against gt/input mismatch); mean over the batch."""
    d2 = square_distance(pred, gt)
    fwd, bwd = d2.min(1)[0], d2.min(2)[0]  # gt -> pred, pred -> gt
    if threshold is not None:
        fwd = torch.where(fwd < fwd.mean(1, keepdim=True) * threshold, fwd, torch.zeros_like(fwd))
        bwd = torch.where(bwd < bwd.mean(1, keepdim=True) * threshold, bwd, torch.zeros_like(bwd))
    return (fwd.mean(1) + bwd.mean(1)).mean()


def repulsion_pugan(pred, h=0.001, k=4):
    """PU-GAN's repulsion: mean over points and their k nearest other points of
    max(0, h - d^2). The original looks the neighbours up in a 20-sample ball of radius 0.07;
    neighbours beyond it have d^2 > 0.0049 > h and add 0 either way, so kNN gives the same loss
    except for the original's padding of sparse balls with their first hit (not reproduced)."""
    d2 = square_distance(pred, pred)
    near = torch.topk(d2, k + 1, dim=-1, largest=False, sorted=True)[0][:, :, 1:]
    return torch.relu(h - near).mean()


def repulsion_punet(pred, radius=0.07, h=0.03, k=4):
    """PU-Net's repulsion: mean over points and their k nearest other points of
    radius - d exp(-d^2 / h^2) (the same 20-sample-ball remark as repulsion_pugan: beyond 0.07
    the kernel is below 1e-2 of its peak)."""
    d2 = square_distance(pred, pred)
    near = torch.topk(d2, k + 1, dim=-1, largest=False, sorted=True)[0][:, :, 1:]
    near = near.clamp_min(1e-12)
    return (radius - torch.sqrt(near) * torch.exp(-near / (h * h))).mean()


def uniform_loss(pred, percentages=(0.004, 0.006, 0.008, 0.010, 0.012), radius=1.0):
    """PU-GAN's uniform loss as its code computes it (`get_uniform_loss`): for each p, floor(0.05
    N) FPS seeds (first seed index 0), a PointNet++ ball query of radius sqrt(p radius) taking
    n = floor(N p) points (sparse balls are padded with their first hit, whose distance 0 then
    counts: the implicit penalty on sparse balls), u = the mean distance of each ball point to its
    nearest other ball point (sqrt(d^2 + 1e-8)), and (u - d_hat)^2 / (d_hat + 1e-8) with
    d_hat = sqrt(pi radius^2 p / n), averaged over balls and batch and weighted (100 p)^2; the
    mean over the p values."""
    bsz, n, _ = pred.shape
    seeds = gather_points(pred, farthest_point_sample(pred, max(1, int(n * 0.05))).unsqueeze(-1))
    seeds = seeds.squeeze(2)
    total = pred.new_zeros(())
    for p in percentages:
        ns = max(2, int(n * p))
        r = math.sqrt(p * radius)
        d_hat = math.sqrt(math.pi * radius * radius * p / ns)
        idx = ball_query(seeds, pred, r, ns)  # [B,S,ns]
        group = gather_points(pred, idx).reshape(-1, ns, 3)
        d2 = square_distance(group, group)
        nn2 = torch.topk(d2, 2, dim=-1, largest=False, sorted=True)[0][:, :, 1]
        u = torch.sqrt(nn2.abs() + 1e-8).mean(-1)
        total = total + ((u - d_hat) ** 2 / (d_hat + 1e-8)).mean() * (p * 100) ** 2
    return total / len(percentages)


def uniform_loss_paper(pred, seeds=50, percentages=(0.004, 0.006, 0.008, 0.010, 0.012),
                       radius=1.0):
    """The uniform loss of the PU-GAN paper (its Eq. 5-6, GPU-GAN's [S1] Eq. 6), in torch: for
    each p, `seeds` FPS seeds, the ball S_j of radius sqrt(p) radius around each, U_imbalance =
    (|S_j| - n_hat)^2 / n_hat with n_hat = N p, and U_clutter = sum over the ball's points of
    (d - d_hat)^2 / d_hat, d the distance to the nearest other point of the ball and d_hat =
    sqrt(2 pi r^2 / (sqrt(3) |S_j|)) (hexagonal spacing); the loss is the mean over balls and
    batch of U_imbalance * U_clutter, averaged over p. A ball's points are looked for among the
    C = max(32, 4 ceil(N max p)) points nearest its seed (so |S_j| is capped at C, 4x the
    largest expected count); a point with no other ball point adds nothing to U_clutter."""
    bsz, n, _ = pred.shape
    centre = gather_points(pred, farthest_point_sample(pred, min(seeds, n)).unsqueeze(-1))
    centre = centre.squeeze(2)  # [B,S,3]
    c = min(n, max(32, 4 * math.ceil(n * max(percentages))))
    d2_seed, cand = torch.topk(square_distance(centre, pred), c, dim=-1, largest=False)
    pts = gather_points(pred, cand)  # [B,S,C,3]
    s = pts.shape[1]
    flat = pts.reshape(bsz * s, c, 3)
    d2 = (square_distance(flat, flat) + torch.eye(c).unsqueeze(0) * 1e6).reshape(bsz, s, c, c)
    total = pred.new_zeros(())
    for p in percentages:
        r = math.sqrt(p) * radius
        inside = (d2_seed < r * r).to(pred.dtype)  # [B,S,C]
        count = inside.sum(-1)  # [B,S]
        n_hat = n * p
        imbalance = (count - n_hat) ** 2 / n_hat
        dn2 = (d2 + (1.0 - inside).unsqueeze(2) * 1e6).min(-1)[0]  # nearest other ball point
        d = torch.sqrt(dn2.clamp_min(0.0) + 1e-12)
        d_hat = torch.sqrt(2.0 * math.pi * r * r / (math.sqrt(3.0) * count.clamp_min(1.0)))
        valid = inside * (dn2 < 1e5).to(pred.dtype)
        clutter = (((d - d_hat.unsqueeze(-1)) ** 2 / d_hat.unsqueeze(-1)) * valid).sum(-1)
        total = total + (imbalance * clutter).mean()
    return total / len(percentages)


def lsgan_d(real_score, fake_score, half=False):
    """Least-squares GAN loss of the discriminator: mean (D(real) - 1)^2 + mean D(fake)^2 (times
    1/2 with `half`, AR-GCN's and GPU-GAN's form)."""
    f = 0.5 if half else 1.0
    return f * (((real_score - 1.0) ** 2).mean() + (fake_score ** 2).mean())


def lsgan_g(fake_score, half=False):
    """Least-squares GAN loss of the generator: mean (D(G(x)) - 1)^2 (times 1/2 with `half`)."""
    return (0.5 if half else 1.0) * ((fake_score - 1.0) ** 2).mean()

