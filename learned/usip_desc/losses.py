"""The descriptor's σ-weighted triplet loss with strong supervision (papers/002 supplement
Eq. 2-3)."""
from typing import Tuple

import torch


def saliency_weights(sigma: torch.Tensor, xi: float) -> torch.Tensor:
    """Eq. 2: w_m = M · ŵ_m / Σ_j ŵ_j with ŵ_m = [ξ − σ_m]_+ (per row of sigma [B,M]); a row
    whose σ are all ≥ ξ gets weight 0 everywhere."""
    w = (xi - sigma).clamp_min(0.0)
    total = w.sum(-1, keepdim=True)
    return torch.where(total > 0, sigma.shape[-1] * w / total.clamp_min(1e-12),
                       torch.zeros_like(w))


def pick_pairs(kp_in_other: torch.Tensor, kp_other: torch.Tensor, rho: float,
               gen: torch.Generator) -> Tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """For each keypoint of X (mapped into X' by the true pose), [B,M]: its positive i (the
    nearest keypoint of X', valid when closer than ρ), and a negative j among the keypoints of
    X' farther than ρ: for a random half of the anchors a random one, for the other half the
    nearest one (hard negatives, as the supplement's §D.2). valid: positive closer than ρ and
    some keypoint farther than ρ."""
    d = torch.cdist(kp_in_other, kp_other)                  # used for selection only
    dpos, pos = d.min(-1)
    beyond = d > rho
    hard = torch.where(beyond, d, torch.full_like(d, float("inf"))).argmin(-1)
    noise = torch.rand(d.shape, generator=gen)
    rand = torch.where(beyond, noise, torch.full_like(noise, -1.0)).argmax(-1)
    use_hard = torch.rand(d.shape[:2], generator=gen) < 0.5
    neg = torch.where(use_hard, hard, rand)
    valid = (dpos < rho) & beyond.any(-1)
    return pos, neg, valid


def weighted_triplet(f: torch.Tensor, f_other: torch.Tensor, pos: torch.Tensor,
                     neg: torch.Tensor, valid: torch.Tensor, w: torch.Tensor,
                     gamma: float) -> torch.Tensor:
    """Eq. 3 over the valid anchors: the mean of w_m [‖f_m − f'_i‖ − ‖f_m − f'_j‖ + γ]_+."""
    b, m, dim = f.shape
    fp = torch.gather(f_other, 1, pos.unsqueeze(-1).expand(b, m, dim))
    fn = torch.gather(f_other, 1, neg.unsqueeze(-1).expand(b, m, dim))
    dp = torch.sqrt(((f - fp) ** 2).sum(-1) + 1e-12)
    dn = torch.sqrt(((f - fn) ** 2).sum(-1) + 1e-12)
    term = w * (dp - dn + gamma).clamp_min(0.0) * valid.float()
    return term.sum() / valid.float().sum().clamp_min(1.0)
