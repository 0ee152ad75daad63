"""The learned upsamplers of papers/001's Table 1 in plain torch ops (TorchScript-scriptable),
written for pcbench from docs/learned_brief.md §3-5 and §7 (no code copied): PU-Net (Yu et al.,
CVPR 2018), the PU-GAN generator and discriminator (Li et al., ICCV 2019), GPU-GAN's dense
graph-convolution discriminator (papers/001; its sizes are our reconstruction, §5) and MPU
(3PU, Wang et al., CVPR 2019; layers from reading yifita/3PU, the brief gives only its outline).

Sizes are the small ones that train on this project's 2-core CPU within the hour (the brief's
§8): patches of P = 128 points, up ratio r = 4 (PU-GAN without its `more_up` x6-then-FPS step).
Tensors are channel-last [B, N, C] and the shared layers are Linear (several times faster than
Conv1d on [B, C, N] here). No BatchNorm, as the originals; Xavier-uniform weights, zero biases.

Contract pcbench-learned/1 (docs/learned.md): forward(patch[B,P,3]) -> [B,rP,3], both in the
frame of a patch normalised to the unit sphere (centroid at the origin, farthest point at 1);
the harness normalises, calls, de-normalises and merges (the order of the rP outputs is free:
PU-Net and PU-GAN give row c P + n for the c-th point made from input point n, MPU 2n + c per
step). No randomness inside.
"""
import math
from typing import List

import torch
from torch import nn
from torch.jit import Final

from learned.common.prims import ball_query, farthest_point_sample, gather_points, \
    interpolate3, knn


def linear(cin: int, cout: int) -> nn.Linear:
    lin = nn.Linear(cin, cout)
    nn.init.xavier_uniform_(lin.weight)
    nn.init.zeros_(lin.bias)
    return lin


class Mlp(nn.Module):
    """Linear layers on the last dimension, each followed by ReLU (LeakyReLU 0.2 with `leaky`)
    except the last when `last_linear`."""
    last_linear: Final[bool]
    leaky: Final[bool]

    def __init__(self, widths: List[int], last_linear: bool = False, leaky: bool = False):
        super().__init__()
        self.layers = nn.ModuleList([linear(widths[i], widths[i + 1])
                                     for i in range(len(widths) - 1)])
        self.last_linear = last_linear
        self.leaky = leaky

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        n = len(self.layers)
        for i, layer in enumerate(self.layers):
            x = layer(x)
            if not (self.last_linear and i == n - 1):
                x = nn.functional.leaky_relu(x, 0.2) if self.leaky else torch.relu(x)
        return x


# ----------------------------------------------------------------------------------------------
# PU-Net

class SetAbstraction(nn.Module):
    """PointNet++ set abstraction: `npoint` FPS centroids (0 = every input point, in input order:
    the brief's fix of PU-Net's SA1 quirk), a ball query of `nsample` points within `radius`,
    [xyz relative to the centroid, features] through the MLP, max over the ball."""
    npoint: Final[int]
    radius: Final[float]
    nsample: Final[int]

    def __init__(self, npoint: int, radius: float, nsample: int, widths: List[int]):
        super().__init__()
        self.npoint, self.radius, self.nsample = npoint, radius, nsample
        self.mlp = Mlp(widths)

    def forward(self, xyz: torch.Tensor, feat: torch.Tensor):
        if self.npoint == 0:
            centre = xyz
        else:
            idx = farthest_point_sample(xyz, min(self.npoint, xyz.shape[1]))
            centre = gather_points(xyz, idx.unsqueeze(-1)).squeeze(2)
        ball = ball_query(centre, xyz, self.radius, self.nsample)  # [B,M,k]
        rel = gather_points(xyz, ball) - centre.unsqueeze(2)
        if feat.shape[2] > 0:
            rel = torch.cat([rel, gather_points(feat, ball)], -1)
        return centre, self.mlp(rel).max(2)[0]


class PUNet(nn.Module):
    """PU-Net: four set abstractions (P, P/2, P/4, P/8 centroids; radii 0.05, 0.1, 0.2, 0.3 of
    the original's 1024-point patch scaled by sqrt(1024 / P) to keep the same number of points
    per ball; 32 samples), the three coarser levels interpolated back to the P points (3-NN
    inverse squared distance) and reduced to 64 channels each, the concatenation [up4, up3, up2,
    SA1, xyz] (259 channels) through r separate 259 -> 256 -> 128 branches, concatenated along the
    points, then 128 -> 64 -> 3 (coordinates)."""
    patch_points: Final[int]
    up_ratio: Final[int]

    def __init__(self, patch_points: int = 128, up_ratio: int = 4):
        super().__init__()
        self.patch_points, self.up_ratio = patch_points, up_ratio
        s = math.sqrt(1024.0 / patch_points)
        self.sa1 = SetAbstraction(0, 0.05 * s, 32, [3, 32, 32, 64])
        self.sa2 = SetAbstraction(patch_points // 2, 0.1 * s, 32, [67, 64, 64, 128])
        self.sa3 = SetAbstraction(patch_points // 4, 0.2 * s, 32, [131, 128, 128, 256])
        self.sa4 = SetAbstraction(patch_points // 8, 0.3 * s, 32, [259, 256, 256, 512])
        self.fp2, self.fp3, self.fp4 = Mlp([128, 64]), Mlp([256, 64]), Mlp([512, 64])
        self.branches = nn.ModuleList([Mlp([259, 256, 128]) for _ in range(up_ratio)])
        self.head = Mlp([128, 64, 3], last_linear=True)

    def forward(self, patch: torch.Tensor) -> torch.Tensor:
        empty = patch.new_zeros(patch.shape[0], patch.shape[1], 0)
        x1, f1 = self.sa1(patch, empty)
        x2, f2 = self.sa2(x1, f1)
        x3, f3 = self.sa3(x2, f2)
        x4, f4 = self.sa4(x3, f3)
        up2 = self.fp2(interpolate3(patch, x2, f2))
        up3 = self.fp3(interpolate3(patch, x3, f3))
        up4 = self.fp4(interpolate3(patch, x4, f4))
        feat = torch.cat([up4, up3, up2, f1, patch], -1)
        out = torch.cat([b(feat) for b in self.branches], 1)  # [B, rP, 128], block order
        return self.head(out)


# ----------------------------------------------------------------------------------------------
# PU-GAN generator

class DenseEdgeConv(nn.Module):
    """PU-GAN's dense_conv: kNN in feature space (k, self dropped), edge feature [x_i, x_j - x_i],
    y = [relu(L1 e) | x_i], y = [relu(L2 y) | y], y = [L3 y | y] (growth 24 each), max over the
    k neighbours: C + 72 channels out."""
    k: Final[int]

    def __init__(self, cin: int, growth: int = 24, k: int = 16):
        super().__init__()
        self.k = k
        self.l1 = linear(2 * cin, growth)
        self.l2 = linear(cin + growth, growth)
        self.l3 = linear(cin + 2 * growth, growth)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        k = min(self.k, x.shape[1] - 1)
        idx = knn(x, x, k + 1)[:, :, 1:]
        xj = gather_points(x, idx)
        xi = x.unsqueeze(2).expand(-1, -1, k, -1)
        y = torch.cat([torch.relu(self.l1(torch.cat([xi, xj - xi], -1))), xi], -1)
        y = torch.cat([torch.relu(self.l2(y)), y], -1)
        y = torch.cat([self.l3(y), y], -1)
        return y.max(2)[0]


class Attention(nn.Module):
    """PU-GAN's self-attention unit: f, g = relu(Linear C -> C/4), h = relu(Linear C -> C),
    beta = softmax_j(g_i . f_j), out = x + gamma beta h with the scalar gamma starting at 0."""

    def __init__(self, c: int):
        super().__init__()
        self.f = linear(c, c // 4)
        self.g = linear(c, c // 4)
        self.h = linear(c, c)
        self.gamma = nn.Parameter(torch.zeros(1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        f, g, h = torch.relu(self.f(x)), torch.relu(self.g(x)), torch.relu(self.h(x))
        beta = torch.softmax(torch.bmm(g, f.transpose(1, 2)), dim=-1)
        return x + self.gamma * torch.bmm(beta, h)


def grid_code(r: int) -> torch.Tensor:
    """PU-GAN's gen_grid: r 2-D codes on the a x b grid of linspace(-0.2, 0.2), a x b = r with a
    the largest divisor of r not above sqrt(r); code c goes with copy c. [r, 2]."""
    a = int(math.sqrt(r))
    while r % a:
        a -= 1
    b = r // a
    xs = torch.linspace(-0.2, 0.2, b) if b > 1 else torch.zeros(1)
    ys = torch.linspace(-0.2, 0.2, a) if a > 1 else torch.zeros(1)
    return torch.stack([xs.repeat_interleave(a), ys.repeat(b)], 1)


class UpBlock(nn.Module):
    """r copies of the features in block order (row c*N + n), each with its 2-D grid code, self
    attention, then 130 -> 256 -> 128."""
    r: Final[int]

    def __init__(self, r: int, c: int = 128):
        super().__init__()
        self.r = r
        self.register_buffer("grid", grid_code(r))
        self.attention = Attention(c + 2)
        self.mlp = Mlp([c + 2, 256, c])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, n, _ = x.shape
        code = self.grid.repeat_interleave(n, 0).unsqueeze(0).expand(b, -1, -1)
        y = torch.cat([x.repeat(1, self.r, 1), code], -1)
        return self.mlp(self.attention(y))


class DownBlock(nn.Module):
    """The r copies of each point's features side by side (PU-GAN's r x 1 kernel), then
    r*128 -> 256 -> 128."""
    r: Final[int]

    def __init__(self, r: int, c: int = 128):
        super().__init__()
        self.r = r
        self.mlp = Mlp([r * c, 256, c])

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        b, rn, c = h.shape
        n = rn // self.r
        side = h.reshape(b, self.r, n, c).permute(0, 2, 1, 3).reshape(b, n, self.r * c)
        return self.mlp(side)


class PUGANGenerator(nn.Module):
    """PU-GAN's generator: layer0 (Linear 3 -> 24, no activation), four dense blocks (feature
    kNN, k 16; widths 120, 240, 360, 480), the up-down-up expansion unit (L = relu(480 -> 128);
    H0 = up(L); E0 = down(H0) - L; H = H0 + up'(E0)) and the coordinate head 128 -> 64 -> 3.
    r' = r (no `more_up` copies, no final FPS: the brief's small configuration)."""
    patch_points: Final[int]
    up_ratio: Final[int]

    def __init__(self, patch_points: int = 128, up_ratio: int = 4):
        super().__init__()
        self.patch_points, self.up_ratio = patch_points, up_ratio
        self.layer0 = linear(3, 24)
        self.dense1 = DenseEdgeConv(24)
        self.prep = nn.ModuleList([Mlp([c, 48]) for c in (120, 240, 360)])
        self.dense = nn.ModuleList([DenseEdgeConv(48) for _ in range(3)])
        self.reduce = Mlp([480, 128])
        self.up0 = UpBlock(up_ratio)
        self.down = DownBlock(up_ratio)
        self.up1 = UpBlock(up_ratio)
        self.head = Mlp([128, 64, 3], last_linear=True)

    def forward(self, patch: torch.Tensor) -> torch.Tensor:
        l0 = self.layer0(patch)
        y = torch.cat([self.dense1(l0), l0], -1)
        for prep, dense in zip(self.prep, self.dense):
            y = torch.cat([dense(prep(y)), y], -1)
        low = self.reduce(y)
        h0 = self.up0(low)
        h = h0 + self.up1(self.down(h0) - low)
        return self.head(h)


# ----------------------------------------------------------------------------------------------
# Discriminators (training only)

def tile_global(x: torch.Tensor) -> torch.Tensor:
    """[B,N,C] -> [B,N,2C]: the global max feature tiled beside each point's."""
    return torch.cat([x.max(1, keepdim=True)[0].expand_as(x), x], -1)


class PUGANDiscriminator(nn.Module):
    """PU-GAN's discriminator: 3 -> 32 -> 64, global max tiled and concatenated (128), self
    attention, 128 -> 128 -> 256, max over the points, fc 256 -> 256 -> 1 (no sigmoid: LSGAN)."""

    def __init__(self):
        super().__init__()
        self.e = Mlp([3, 32, 64], last_linear=True)
        self.attention = Attention(128)
        self.f = Mlp([128, 128, 256], last_linear=True)
        self.fc = Mlp([256, 256, 1], last_linear=True)

    def forward(self, pts: torch.Tensor) -> torch.Tensor:
        y = self.attention(tile_global(self.e(pts)))
        return self.fc(self.f(y).max(1)[0]).squeeze(-1)


class GraphConv(nn.Module):
    """y_p = LeakyReLU_0.2(W_c f_p + W_n mean_{q in kNN(p)} f_q), neighbours `idx` [B,N,k]."""

    def __init__(self, cin: int, cout: int):
        super().__init__()
        self.centre = linear(cin, cout)
        self.neigh = nn.Linear(cin, cout, bias=False)
        nn.init.xavier_uniform_(self.neigh.weight)

    def forward(self, f: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
        return nn.functional.leaky_relu(
            self.centre(f) + self.neigh(gather_points(f, idx).mean(2)), 0.2)


class GPUGANDiscriminator(nn.Module):
    """GPU-GAN's discriminator as reconstructed in the brief (§5; papers/001 gives its parts,
    not its sizes): the PU-GAN D's first layers and global feature (128 channels), a pooling block
    (FPS to `pooled` of the points, each centroid the max over the features of its 8 nearest
    points), three densely connected graph-convolution blocks (growth 64, kNN 8 in coordinate
    space over the pooled points, self excluded, mean of the neighbours - the paper's Eq. 3 sums:
    a stated deviation), 320 -> 64 (LeakyReLU) -> 1 per point, the mean over the pooled points."""
    pooled: Final[int]
    k: Final[int]

    def __init__(self, pooled: int = 128, k: int = 8):
        super().__init__()
        self.pooled, self.k = pooled, k
        self.e = Mlp([3, 32, 64], last_linear=True)
        self.blocks = nn.ModuleList([GraphConv(128 + 64 * i, 64) for i in range(3)])
        self.head = Mlp([320, 64, 1], last_linear=True, leaky=True)

    def forward(self, pts: torch.Tensor) -> torch.Tensor:
        f = tile_global(self.e(pts))
        m = min(self.pooled, pts.shape[1])
        centre = gather_points(pts, farthest_point_sample(pts, m).unsqueeze(-1)).squeeze(2)
        f = gather_points(f, knn(centre, pts, self.k)).max(2)[0]
        idx = knn(centre, centre, self.k + 1)[:, :, 1:]
        for block in self.blocks:
            f = torch.cat([f, block(f, idx)], -1)
        return self.head(f).mean(1).squeeze(-1)


# ----------------------------------------------------------------------------------------------
# MPU (3PU: Wang et al., CVPR 2019), read from yifita/3PU's dense_interlevelplus.py

class DenseBlocks(nn.Module):
    """3PU's feature extractor: Linear 3 -> 24 (no activation), four dense edge-convolution
    blocks (feature kNN k, growth 12, 3 layers), each after the first behind a 24-channel prep
    layer, each output concatenated with its input: 24 -> 84 -> 144 -> 204 -> 264 channels."""

    def __init__(self, k: int = 32):
        super().__init__()
        self.layer0 = linear(3, 24)
        self.first = DenseEdgeConv(24, growth=12, k=k)
        self.prep = nn.ModuleList([Mlp([c, 24]) for c in (84, 144, 204)])
        self.blocks = nn.ModuleList([DenseEdgeConv(24, growth=12, k=k) for _ in range(3)])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.layer0(x)
        out = torch.cat([self.first(y), y], -1)
        for prep, block in zip(self.prep, self.blocks):
            out = torch.cat([block(prep(out)), out], -1)
        return out


class MpuLevel(nn.Module):
    """One x2 step of MPU: features of the (normalised) points, an optional inter-level skip
    (0.2 x the lower level's features at the `fm_knn` nearest lower-level points, weighted by
    exp(-d / (h / 2)) in feature and in coordinate space, h the mean nearest distance), two
    copies of each point's features with the 1-D codes -0.2 and 0.2 (point-major: row 2n + c),
    265 -> 128 -> 128 -> 64 -> 3 offsets added to the copied point."""
    fm_knn: Final[int]

    def __init__(self, k: int = 32, fm_knn: int = 5):
        super().__init__()
        self.fm_knn = fm_knn
        self.features = DenseBlocks(k)
        self.register_buffer("code", torch.tensor([[-0.2], [0.2]]))
        self.up = Mlp([265, 128, 128])
        self.head = Mlp([128, 64, 3], last_linear=True)

    def forward(self, x: torch.Tensor, low_xyz: torch.Tensor, low_feat: torch.Tensor,
                skip: bool):
        f = self.features(x)
        if skip:
            k = min(self.fm_knn, low_xyz.shape[1])
            idx = knn(x, low_xyz, k)
            nf, nx = gather_points(low_feat, idx), gather_points(low_xyz, idx)
            # the weights carry no gradient (3PU's stop_gradient)
            df = ((f.detach().unsqueeze(2) - nf.detach()) ** 2).sum(-1)
            ds = ((x.detach().unsqueeze(2) - nx.detach()) ** 2).sum(-1)
            hf = df.min(2)[0].mean(1).view(-1, 1, 1).clamp_min(1e-12)
            hs = ds.min(2)[0].mean(1).view(-1, 1, 1).clamp_min(1e-12)
            w = torch.exp(-df / (hf / 2)) * torch.exp(-ds / (hs / 2))
            w = w / (w + 1e-5).sum(2, keepdim=True)
            f = f + 0.2 * (w.unsqueeze(-1) * nf).sum(2)
        b, n, c = f.shape
        copies = f.unsqueeze(2).expand(b, n, 2, c).reshape(b, 2 * n, c)
        code = self.code.repeat(n, 1).unsqueeze(0).expand(b, -1, -1)
        h = self.up(torch.cat([copies, code], -1))
        base = x.unsqueeze(2).expand(b, n, 2, 3).reshape(b, 2 * n, 3)
        return base + self.head(h), f


class MPU(nn.Module):
    """MPU, progressive x2 steps (two levels for r = 4), each with its own weights: level 1 on the
    patch; level 2 on level 1's output renormalised (centroid, farthest point), with the skip
    from level 1's features, its output mapped back. Point-major output order."""
    patch_points: Final[int]
    up_ratio: Final[int]

    def __init__(self, patch_points: int = 128, up_ratio: int = 4, k: int = 32, fm_knn: int = 5):
        super().__init__()
        self.patch_points, self.up_ratio = patch_points, up_ratio
        levels = int(round(math.log2(up_ratio)))
        self.levels = nn.ModuleList([MpuLevel(k, fm_knn) for _ in range(levels)])

    def forward_levels(self, patch: torch.Tensor, levels: int) -> torch.Tensor:
        """The output of the first `levels` levels (training's curriculum uses 1, then all)."""
        x = patch
        low_xyz, low_feat = patch, patch
        for i, level in enumerate(self.levels):
            if i >= levels:
                pass
            elif i == 0:
                x, low_feat = level(x, low_xyz, low_feat, False)
                low_xyz = patch
            else:
                c = x.mean(1, keepdim=True)
                r = ((x - c) ** 2).sum(2).max(1)[0].sqrt().view(-1, 1, 1).clamp_min(1e-12)
                y, f = level((x - c) / r, (low_xyz - c) / r, low_feat, True)
                low_xyz, low_feat = x, f
                x = y * r + c
        return x

    def forward(self, patch: torch.Tensor) -> torch.Tensor:
        return self.forward_levels(patch, len(self.levels))


GENERATORS = {"pu_net": PUNet, "pu_gan": PUGANGenerator, "gpu_gan": PUGANGenerator, "mpu": MPU}


def parameter_count(module: nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())
