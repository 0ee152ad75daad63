"""Point primitives in plain torch ops (TorchScript-scriptable), shared by the learned models.

Written for pcbench from the descriptions in docs/learned_brief.md (no code copied): squared
distances computed by hand and clamped at 0 (torch.cdist's matrix-multiply path is imprecise
and its sqrt has NaN gradients at 0), kNN by topk, gathers on dense tensors (no custom ops).
"""
from typing import Tuple

import torch


def square_distance(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """[B,N,3] x [B,M,3] -> [B,N,M] squared Euclidean distances, clamped at 0."""
    d = (a * a).sum(-1, keepdim=True) - 2.0 * torch.bmm(a, b.transpose(1, 2)) \
        + (b * b).sum(-1).unsqueeze(1)
    return d.clamp_min(0.0)


def knn(query: torch.Tensor, ref: torch.Tensor, k: int) -> torch.Tensor:
    """Indices [B,M,k] of the k nearest points of ref [B,N,3] to each query [B,M,3], nearest
    first (a query that is a ref point gets itself at rank 0)."""
    d = square_distance(query, ref)
    return torch.topk(d, k, dim=-1, largest=False, sorted=True)[1]


def gather_points(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """x [B,N,C], idx [B,M,k] -> [B,M,k,C]."""
    b, m, k = idx.shape
    c = x.shape[2]
    flat = idx.reshape(b, m * k, 1).expand(b, m * k, c)
    return torch.gather(x, 1, flat).reshape(b, m, k, c)


def farthest_point_sample(x: torch.Tensor, m: int, start: int = 0) -> torch.Tensor:
    """Indices [B,m] of m farthest points of x [B,N,3] (squared distances; ties -> lowest
    index, as torch.argmax returns the first maximum), starting at index `start`."""
    b, n, _ = x.shape
    mind = torch.full((b, n), 1e10, dtype=x.dtype, device=x.device)
    out = torch.zeros((b, m), dtype=torch.long, device=x.device)
    far = torch.full((b,), start, dtype=torch.long, device=x.device)
    rows = torch.arange(b, device=x.device)
    for i in range(m):
        out[:, i] = far
        centre = x[rows, far].unsqueeze(1)
        d = ((x - centre) ** 2).sum(-1)
        mind = torch.minimum(mind, d)
        far = torch.argmax(mind, dim=1)
    return out


def nearest(a: torch.Tensor, b: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor]:
    """For each point of a [B,N,3]: Euclidean distance to its nearest point of b [B,M,3] and
    that point's index ([B,N] each); sqrt only on the minima (+1e-12 against NaN gradients)."""
    d2, j = square_distance(a, b).min(dim=-1)
    return torch.sqrt(d2 + 1e-12), j


def ball_query(query: torch.Tensor, ref: torch.Tensor, radius: float, n: int) -> torch.Tensor:
    """PointNet++'s ball query: for each query [B,M,3], the first `n` indices of ref [B,N,3] in
    index order with squared distance < radius^2 (strict), padded with the first hit; a query
    with no hit gets index 0 throughout. [B,M,n] (n is capped at N)."""
    b, m, _ = query.shape
    nref = ref.shape[1]
    n = min(n, nref)
    d2 = square_distance(query, ref)
    order = torch.arange(nref, device=ref.device).view(1, 1, nref).expand(b, m, nref)
    key = torch.where(d2 < radius * radius, order, torch.full_like(order, nref))
    first = torch.sort(key, dim=-1)[0][:, :, :n]
    pad = first[:, :, :1].expand(b, m, n)
    idx = torch.where(first == nref, pad, first)
    return torch.where(idx == nref, torch.zeros_like(idx), idx)


def interpolate3(xyz: torch.Tensor, ref: torch.Tensor, feat: torch.Tensor) -> torch.Tensor:
    """PointNet++'s feature propagation: features feat [B,M,C] of ref [B,M,3] at xyz [B,N,3] by
    inverse squared-distance weights (max(d^2, 1e-10)) over the 3 nearest ref points (fewer when
    M < 3). [B,N,C]."""
    k = min(3, ref.shape[1])
    d2, idx = torch.topk(square_distance(xyz, ref), k, dim=-1, largest=False, sorted=True)
    w = 1.0 / d2.clamp_min(1e-10)
    w = w / w.sum(-1, keepdim=True)
    return (gather_points(feat, idx) * w.unsqueeze(-1)).sum(2)
