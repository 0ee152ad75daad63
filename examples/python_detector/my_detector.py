#!/usr/bin/env python3
"""A keypoint detector in Python for pcbench's external_detector (see README, "Your own method").

Local curvature: for every point, the covariance of its k nearest neighbours (the point
included) has eigenvalues l0 <= l1 <= l2; the surface variation l0 / (l0 + l1 + l2) is 0 on a
plane and up to 1/3 where the surface bends or is noisy (Pauly et al. 2002). Keypoints are the
points whose variation is the largest among their k neighbours (non-maximum suppression), with
the variation as response. pcbench keeps the strongest K (the detector's `keypoints`).

usage: my_detector.py INPUT OUTPUT [--k K] [--min-variation V]
  INPUT   the cloud pcbench wrote ({input}): ASCII PLY (input_format=ply, the default) or .xyz
  OUTPUT  where to write the keypoints ({output}): one line 'index response' per keypoint,
          index = 0-based point index in INPUT (keypoints_as=indices, the default)

Only numpy: neighbours by brute force in blocks (fine for the ~10k points of a voxelised scan).
"""
import argparse

import numpy as np


def read_points(path):
    """x y z of an ASCII PLY written by pcbench, or of an .xyz file."""
    if not path.endswith(".ply"):
        return np.loadtxt(path, usecols=(0, 1, 2), ndmin=2)
    with open(path) as f:
        names, count, header = [], 0, 0
        for line in f:
            header += 1
            t = line.split()
            if t[:2] == ["format", "binary_little_endian"]:
                raise SystemExit("my_detector.py: use input_format ply (ASCII) or xyz")
            if t[:2] == ["element", "vertex"]:
                count = int(t[2])
            elif t and t[0] == "property":
                names.append(t[-1])
            elif t == ["end_header"]:
                break
    cols = [names.index(c) for c in "xyz"]
    return np.loadtxt(path, skiprows=header, max_rows=count, usecols=cols, ndmin=2)


def knn(points, k, block=512):
    """Indices of the k nearest neighbours of every point (itself included), shape (n, k)."""
    p = points.astype(np.float64)
    sq = (p * p).sum(1)
    out = np.empty((len(p), k), dtype=np.int64)
    for s in range(0, len(p), block):
        d = sq[s : s + block, None] + sq[None, :] - 2.0 * p[s : s + block] @ p.T
        out[s : s + block] = np.argpartition(d, k - 1, axis=1)[:, :k]
    return out


def surface_variation(points, nbrs):
    q = points[nbrs]  # (n, k, 3)
    q = q - q.mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", q, q) / nbrs.shape[1]
    ev = np.linalg.eigvalsh(cov)  # ascending
    return ev[:, 0] / np.maximum(ev.sum(axis=1), 1e-30)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("input")
    ap.add_argument("output")
    ap.add_argument("--k", type=int, default=20, help="neighbours (covariance and suppression)")
    ap.add_argument("--min-variation", type=float, default=0.0, help="drop flatter points")
    a = ap.parse_args()

    points = read_points(a.input)
    k = max(3, min(a.k, len(points)))
    nbrs = knn(points, k)
    var = surface_variation(points, nbrs)
    keep = (var >= var[nbrs].max(axis=1)) & (var > a.min_variation)  # local maxima
    idx = np.flatnonzero(keep)
    idx = idx[np.argsort(-var[idx], kind="stable")]  # strongest first (pcbench sorts anyway)
    np.savetxt(a.output, np.c_[idx, var[idx]], fmt=["%d", "%.9g"],
               header="index response (surface variation, k=%d)" % k)


if __name__ == "__main__":
    main()
