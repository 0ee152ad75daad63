"""Per-point features as the C++ harness computes them for learned models (docs/learned.md,
"Preprocessing"), here for making training data: the normal and curvature of each point over
the plane fit of its neighbours, PCL's definition as our normals kernel implements it
(kernels/normals/normals_kernel.hpp):
- neighbours: the points whose float squared distance (x, y, z summed in that order) is below
  float(r^2), the point itself included, found through a grid of r-sized cells;
- covariance of the neighbours, normal = eigenvector of the smallest eigenvalue, flipped towards
  the viewpoint (the sensor at the origin), curvature = |smallest eigenvalue / trace|;
- fewer than 3 neighbours -> normal 0 and curvature 0 (the harness writes 0 where the kernel
  gives NaN).
The kernel sums in float, this in float64: the two agree to float rounding
(tests/learned/test_usip.py compares them on a scan).
"""
import torch


def radius_pairs(points: torch.Tensor, radius: float):
    """(i, j) of every ordered pair (self pairs included) with float squared distance < r^2."""
    p = points.float()
    n = p.shape[0]
    cell = torch.floor(p.double() / radius).long()
    cell = cell - cell.min(0)[0] + 1
    dims = cell.max(0)[0] + 2
    key = (cell[:, 0] * dims[1] + cell[:, 1]) * dims[2] + cell[:, 2]
    sorted_key, order = torch.sort(key)
    ii, jj = [], []
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                target = key + (dx * dims[1] + dy) * dims[2] + dz
                lo = torch.searchsorted(sorted_key, target, right=False)
                hi = torch.searchsorted(sorted_key, target, right=True)
                cnt = hi - lo
                total = int(cnt.sum())
                if total == 0:
                    continue
                i = torch.repeat_interleave(torch.arange(n), cnt)
                start = torch.repeat_interleave(lo - (torch.cumsum(cnt, 0) - cnt), cnt)
                j = order[start + torch.arange(total)]
                d = p[i] - p[j]
                d2 = (d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]) + d[:, 2] * d[:, 2]
                keep = d2 < torch.tensor(radius * radius, dtype=torch.float32)
                ii.append(i[keep])
                jj.append(j[keep])
    return torch.cat(ii), torch.cat(jj)


def normals_curvature(points: torch.Tensor, radius: float) -> torch.Tensor:
    """points [N,3] float32 -> features [N,4] float32 = (nx, ny, nz, curvature)."""
    n = points.shape[0]
    i, j = radius_pairs(points, radius)
    p = points.double()
    off = p[j] - p[i]
    cnt = torch.zeros(n, dtype=torch.float64).index_add_(0, i, torch.ones_like(off[:, 0]))
    s1 = torch.zeros((n, 3), dtype=torch.float64).index_add_(0, i, off)
    s2 = torch.zeros((n, 9), dtype=torch.float64).index_add_(
        0, i, (off.unsqueeze(2) * off.unsqueeze(1)).reshape(-1, 9))
    c = cnt.clamp_min(1.0)
    mean = s1 / c.unsqueeze(1)
    cov = s2.reshape(n, 3, 3) / c.reshape(n, 1, 1) - mean.unsqueeze(2) * mean.unsqueeze(1)
    evals, evecs = torch.linalg.eigh(cov)
    normal = evecs[:, :, 0]
    trace = evals.sum(1)
    curv = torch.where(trace > 0, (evals[:, 0] / trace).abs(), torch.zeros_like(trace))
    flip = ((-p) * normal).sum(1) < 0
    normal = torch.where(flip.unsqueeze(1), -normal, normal)
    feat = torch.cat([normal, curv.unsqueeze(1)], 1)
    ok = (cnt >= 3).unsqueeze(1)
    return torch.where(ok, feat, torch.zeros_like(feat)).float()
