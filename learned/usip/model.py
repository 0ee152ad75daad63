"""USIP detector (Li & Lee, ICCV 2019), a small version that trains on this project's 2-core
CPU in an hour, written for pcbench from the description in docs/learned_brief.md (no code copied).

The network is the paper's feature-proposal network in its kNN variant (the dense-tensor form
recommended for TorchScript): each node takes its `point_k` nearest points, centred on the node,
with their normal and curvature; a PointNet over them (max-pooled, tiled back and run again)
gives the node feature F1; a kNN module over the `node_k` nearest nodes (coordinates relative to
the node) gives F2; a head on [F1, F2] proposes a keypoint offset from the node and a σ
(softplus + 1e-3). Smaller than the paper (C1 = 64, F2 256 wide, point_k 32, node_k 8 at
N = 8192, M = 256 - the paper's K/M = 16/512 ratio): see models/usip/README.md.

Contract pcbench-learned/1: forward(xyz[B,N,3], feat[B,N,4], nodes[B,M,3]) -> (kp[B,M,3],
sigma[B,M]); sensor frame, metres; σ lower is better; no randomness inside.
"""
from typing import List, Tuple

import torch
from torch import nn

from learned.common.prims import gather_points, knn


class Mlp(nn.Module):
    """Shared per-row layers on channel-last tensors: Linear -> BatchNorm -> ReLU each, the last
    one plain Linear when `last_linear`. Linear on [rows, C] is several times faster than Conv1d
    on [B, C, N] here."""

    def __init__(self, widths: List[int], last_linear: bool = False):
        super().__init__()
        layers = []
        for i in range(len(widths) - 1):
            lin = nn.Linear(widths[i], widths[i + 1])
            nn.init.normal_(lin.weight, 0.0, (2.0 / widths[i]) ** 0.5)
            nn.init.zeros_(lin.bias)
            layers.append(lin)
            if not (last_linear and i == len(widths) - 2):
                layers.append(nn.BatchNorm1d(widths[i + 1], momentum=0.1))
                layers.append(nn.ReLU(inplace=True))
        self.layers = nn.ModuleList(layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        shape = x.shape
        y = x.reshape(-1, shape[-1])
        for layer in self.layers:
            y = layer(y)
        out_shape: List[int] = list(shape[:-1])
        out_shape.append(y.shape[-1])
        return y.reshape(out_shape)


class UsipDetector(nn.Module):
    def __init__(self, features: int = 4, point_k: int = 32, node_k: int = 8, c1: int = 64,
                 c2: int = 256):
        super().__init__()
        self.point_k = point_k
        self.node_k = node_k
        self.pn1 = Mlp([3 + features, c1, c1, c1])
        self.pn2 = Mlp([2 * c1, c1, c1])
        self.knn1 = Mlp([3 + c1, c2 // 2, c2 // 2, c2 // 2])
        self.knn2 = Mlp([c2, c2, c2])
        self.head = Mlp([c1 + c2, 256, 128, 4], last_linear=True)
        last = self.head.layers[-1]
        nn.init.normal_(last.weight, 0.0, 1e-4)
        nn.init.zeros_(last.bias)

    def forward(self, xyz: torch.Tensor, feat: torch.Tensor,
                nodes: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor]:
        # 1. each node's point_k nearest points, centred on the node, with their features
        idx = knn(nodes, xyz, self.point_k)                          # [B,M,k]
        local = gather_points(xyz, idx) - nodes.unsqueeze(2)         # [B,M,k,3]
        x = torch.cat([local, gather_points(feat, idx)], -1)         # [B,M,k,3+F]
        x = self.pn1(x)
        pooled = x.max(dim=2, keepdim=True)[0].expand_as(x)
        x = self.pn2(torch.cat([x, pooled], -1))
        f1 = x.max(dim=2)[0]                                         # [B,M,c1]
        # 2. the node_k nearest nodes (self included), coordinates relative to the node
        nidx = knn(nodes, nodes, self.node_k)                        # [B,M,K]
        rel = gather_points(nodes, nidx) - nodes.unsqueeze(2)
        y = self.knn1(torch.cat([rel, gather_points(f1, nidx)], -1))  # [B,M,K,c2/2]
        pooled = y.max(dim=2, keepdim=True)[0].expand_as(y)
        y = self.knn2(torch.cat([y, pooled], -1))
        f2 = y.max(dim=2)[0]                                         # [B,M,c2]
        # 3. head: offset from the node and sigma
        o = self.head(torch.cat([f1, f2], -1))                       # [B,M,4]
        kp = nodes + o[:, :, 0:3]
        sigma = torch.nn.functional.softplus(o[:, :, 3]) + 1e-3
        return kp, sigma
