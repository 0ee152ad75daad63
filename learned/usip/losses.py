"""USIP's training losses (docs/learned_brief.md §2.2), in plain torch."""
import torch

from learned.common.prims import nearest


def probabilistic_chamfer(kp_src_in_dst: torch.Tensor, sigma_src: torch.Tensor,
                          kp_dst: torch.Tensor, sigma_dst: torch.Tensor) -> torch.Tensor:
    """L_c: for each source keypoint (mapped into the destination frame by the true pose) the
    nearest destination keypoint j*, d its Euclidean distance, s = (σ_i + σ'_j*)/2, the mean
    over (B, M) of ln s + d / s (the negative log-likelihood of an exponential distribution
    on d); plus the same from destination to source."""
    d_f, j_f = nearest(kp_src_in_dst, kp_dst)
    s_f = 0.5 * (sigma_src + torch.gather(sigma_dst, 1, j_f))
    d_b, j_b = nearest(kp_dst, kp_src_in_dst)
    s_b = 0.5 * (sigma_dst + torch.gather(sigma_src, 1, j_b))
    return (torch.log(s_f) + d_f / s_f).mean() + (torch.log(s_b) + d_b / s_b).mean()


def point_to_point(kp: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """L_p without its weight: the mean over keypoints of the distance to the nearest point
    of the cloud."""
    return nearest(kp, points)[0].mean()
