"""The USIP paper's keypoint descriptor "Our Desc." (papers/002 supplement §D), reconstructed:
the paper shows its layers only in a figure our copy lacks, so this is a 3DFeat-Net-style
PointNet on the ball around each keypoint, written for pcbench (no code copied).

For each keypoint: its `samples` nearest points, those farther than `radius` replaced by the
nearest one (a ball of at most `samples` points, padded as USIP's ball query pads); coordinates
relative to the keypoint, turned about z so that the ball's centroid lies on +x (an azimuth
frame from the geometry, so the descriptor does not depend on the scan's heading; 3DFeat-Net
learns this angle instead), divided by the radius; normals turned the same way, curvature as
is. PointNet 7→32→64→96, max, tile + concat, 192→96→96, max, 96→96→dim, L2-normalised.

Contract pcbench-learned/1: forward(xyz[B,N,3], feat[B,N,4], kp[B,K,3]) -> desc[B,K,dim].
"""
import torch
from torch import nn

from learned.common.prims import gather_points, knn
from learned.usip.model import Mlp


class UsipDescriptor(nn.Module):
    def __init__(self, features: int = 4, samples: int = 64, radius: float = 2.0, dim: int = 32):
        super().__init__()
        self.samples = samples
        self.radius = radius
        self.pn1 = Mlp([3 + features, 32, 64, 96])
        self.pn2 = Mlp([192, 96, 96])
        self.head = Mlp([96, 96, dim], last_linear=True)

    def forward(self, xyz: torch.Tensor, feat: torch.Tensor, kp: torch.Tensor) -> torch.Tensor:
        idx = knn(kp, xyz, self.samples)                              # [B,K,S]
        local = gather_points(xyz, idx) - kp.unsqueeze(2)             # [B,K,S,3]
        f = gather_points(feat, idx)                                  # [B,K,S,F]
        far = (local * local).sum(-1, keepdim=True) > self.radius * self.radius
        local = torch.where(far, local[:, :, 0:1, :].expand_as(local), local)
        f = torch.where(far, f[:, :, 0:1, :].expand_as(f), f)
        # azimuth frame: the centroid of the ball on +x
        c = local[:, :, :, 0:2].mean(2)                               # [B,K,2]
        norm = torch.sqrt((c * c).sum(-1, keepdim=True) + 1e-12)
        cs = (c / norm).unsqueeze(2)                                  # [B,K,1,2] = (cos, sin)
        x = local[:, :, :, 0:1] * cs[..., 0:1] + local[:, :, :, 1:2] * cs[..., 1:2]
        y = local[:, :, :, 1:2] * cs[..., 0:1] - local[:, :, :, 0:1] * cs[..., 1:2]
        nx = f[:, :, :, 0:1] * cs[..., 0:1] + f[:, :, :, 1:2] * cs[..., 1:2]
        ny = f[:, :, :, 1:2] * cs[..., 0:1] - f[:, :, :, 0:1] * cs[..., 1:2]
        pts = torch.cat([x, y, local[:, :, :, 2:3]], -1) / self.radius
        h = self.pn1(torch.cat([pts, nx, ny, f[:, :, :, 2:]], -1))   # [B,K,S,96]
        pooled = h.max(dim=2, keepdim=True)[0].expand_as(h)
        h = self.pn2(torch.cat([h, pooled], -1)).max(dim=2)[0]       # [B,K,96]
        d = self.head(h)
        return d / torch.sqrt((d * d).sum(-1, keepdim=True) + 1e-12)
