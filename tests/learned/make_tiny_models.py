#!/usr/bin/python3
"""Tiny TorchScript models for tests/test_learned_runtime.cpp (contract pcbench-learned/1,
docs/learned.md): usage `make_tiny_models.py OUT_DIR`. Writes OUT_DIR/<name>.pt for every model
below and OUT_DIR/done last. Exits 3 with a message when torch cannot be imported.

Models whose outputs are known functions of their inputs (so the test computes the expected
keypoints and descriptors by hand), one with realistic layer widths for the thread test, and
broken ones for the error paths."""
import json
import os
import sys

try:
    import torch
    from torch import Tensor, nn
except Exception as e:  # noqa: BLE001 (any import failure means the same: no usable torch)
    print(f"make_tiny_models.py: cannot import torch ({e}); run scripts/setup", file=sys.stderr)
    sys.exit(3)

from typing import Tuple

FEATURES = ["nx", "ny", "nz", "curv"]


def meta(kind, name, **extra):
    m = {
        "contract": "pcbench-learned/1",
        "kind": kind,
        "name": name,
        "torch_version": torch.__version__,
        "frame": "sensor",
        "units": "m",
        "features": FEATURES,
    }
    if kind == "detector":
        m.update(inputs=["xyz", "feat", "nodes"], outputs=["kp", "score"],
                 score_order="ascending",
                 preprocess={"points": 256, "nodes": 32, "node_subset": 0.25,
                             "normal_radius_m": 0.05})
    else:
        m.update(inputs=["xyz", "feat", "kp"], outputs=["desc"], dim=8,
                 preprocess={"points": 256, "normal_radius_m": 0.05})
    m.update(extra)
    return m


def up_meta(name, **extra):
    m = {"contract": "pcbench-learned/1", "kind": "upsampler", "name": name,
         "torch_version": torch.__version__, "inputs": ["patch"], "outputs": ["points"],
         "features": [], "frame": "unit_sphere_patch", "units": "patch_radius", "up_ratio": 2,
         "preprocess": {"points": 32, "seeds_ratio": 3}}
    m.update(extra)
    return m


class UpHalf(nn.Module):
    """r = 2: each patch point, then the point halfway between it and the patch centre (the
    origin of the normalised patch): row c P + n = (1 - c / 2) patch[n]."""

    def forward(self, patch: Tensor) -> Tensor:
        return torch.cat([patch, 0.5 * patch], dim=1)


class UpSame(nn.Module):
    """Returns the patch itself: [B,P,3], not the [B,2P,3] its metadata promises."""

    def forward(self, patch: Tensor) -> Tensor:
        return patch


class UpNan(nn.Module):
    def forward(self, patch: Tensor) -> Tensor:
        return torch.cat([patch, torch.full_like(patch, float("nan"))], dim=1)


class Shift(nn.Module):
    """kp = nodes + 0.1, sigma = 1 + nodes.x."""

    def forward(self, xyz: Tensor, feat: Tensor, nodes: Tensor) -> Tuple[Tensor, Tensor]:
        return nodes + 0.1, 1.0 + nodes[:, :, 0]


class ShortScore(nn.Module):
    """score has two entries fewer than there are nodes."""

    def forward(self, xyz: Tensor, feat: Tensor, nodes: Tensor) -> Tuple[Tensor, Tensor]:
        return nodes + 0.1, 1.0 + nodes[:, 2:, 0]


class NanScore(nn.Module):
    """sigma is NaN at the first three nodes."""

    def forward(self, xyz: Tensor, feat: Tensor, nodes: Tensor) -> Tuple[Tensor, Tensor]:
        s = 1.0 + nodes[:, :, 0]
        nan = torch.full_like(s[:, :3], float("nan"))
        return nodes, torch.cat([nan, s[:, 3:]], dim=1)


class OneOutput(nn.Module):
    """A detector that returns a tensor, not the (kp, score) tuple."""

    def forward(self, xyz: Tensor, feat: Tensor, nodes: Tensor) -> Tensor:
        return nodes


class Wide(nn.Module):
    """Realistic layer widths over all points: per-point Linear 7->64->128, max-pool, a conv1d on
    the nodes, node-to-point matmul with topk and a gathered max; kp and sigma as in USIP."""

    def __init__(self):
        super().__init__()
        self.point1 = nn.Linear(7, 64)
        self.point2 = nn.Linear(64, 128)
        self.node_conv = nn.Conv1d(3, 64, 1)
        self.head1 = nn.Linear(64 + 128 + 128, 128)
        self.head2 = nn.Linear(128, 4)

    def forward(self, xyz: Tensor, feat: Tensor, nodes: Tensor) -> Tuple[Tensor, Tensor]:
        h = torch.relu(self.point2(torch.relu(self.point1(torch.cat([xyz, feat], dim=2)))))
        g = h.max(dim=1).values  # [1,128]
        nf = torch.relu(self.node_conv(nodes.transpose(1, 2))).transpose(1, 2)  # [1,M,64]
        d2 = (nodes * nodes).sum(2, keepdim=True) - 2.0 * torch.matmul(nodes, xyz.transpose(1, 2))
        idx = torch.topk(d2, 8, dim=2, largest=False, sorted=True).indices  # [1,M,8]
        b, m, k = idx.shape
        near = torch.gather(h, 1, idx.reshape(b, m * k, 1).expand(b, m * k, 128))
        local = near.reshape(b, m, k, 128).max(dim=2).values
        z = torch.cat([nf, local, g.unsqueeze(1).expand(b, m, 128)], dim=2)
        o = self.head2(torch.relu(self.head1(z)))
        kp = nodes + 0.1 * torch.tanh(o[:, :, :3])
        sigma = nn.functional.softplus(o[:, :, 3]) + 1e-3
        return kp, sigma


class DescribeKnown(nn.Module):
    """desc = normalise([kp, 1, feat of the nearest xyz point]) (D = 8 with 4 features)."""

    def forward(self, xyz: Tensor, feat: Tensor, kp: Tensor) -> Tensor:
        d2 = ((kp.unsqueeze(2) - xyz.unsqueeze(1)) ** 2).sum(3)  # [1,K,N]
        nearest = torch.argmin(d2, dim=2)  # [1,K]
        f = torch.gather(feat, 1, nearest.unsqueeze(2).expand(-1, -1, feat.shape[2]))
        raw = torch.cat([kp, torch.ones_like(kp[:, :, :1]), f], dim=2)
        return raw / (raw * raw).sum(2, keepdim=True).sqrt()


class DescribeNan(nn.Module):
    def forward(self, xyz: Tensor, feat: Tensor, kp: Tensor) -> Tensor:
        return torch.full([1, kp.shape[1], 8], float("nan"))


def save(module, path, meta_obj, freeze=True):
    m = torch.jit.script(module.eval())
    if freeze:
        m = torch.jit.freeze(m)
    extra = {} if meta_obj is None else {
        "pcbench.json": meta_obj if isinstance(meta_obj, str) else json.dumps(meta_obj)}
    torch.jit.save(m, path, _extra_files=extra)


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    torch.manual_seed(5)
    p = lambda name: os.path.join(out, name + ".pt")  # noqa: E731
    save(Shift(), p("det_shift"), meta("detector", "tiny_shift"))
    save(Shift(), p("det_shift_desc"),
         meta("detector", "tiny_shift_desc", score_order="descending"))
    save(Shift(), p("det_nofeat"), meta("detector", "tiny_nofeat", features=[]))
    save(Wide(), p("det_wide"), meta("detector", "tiny_wide", preprocess={
        "points": 16384, "nodes": 512, "node_subset": 0.25, "normal_radius_m": 0.05}))
    save(DescribeKnown(), p("desc_known"), meta("descriptor", "tiny_known"))
    # Broken ones.
    save(Shift(), p("bad_kind"), meta("upsampler", "tiny_shift"))
    save(Shift(), p("bad_contract"), meta("detector", "x", contract="pcbench-learned/0"))
    save(Shift(), p("bad_feature"), meta("detector", "x", features=["nx", "rgb"]))
    no_features = meta("detector", "x")
    del no_features["features"]
    save(Shift(), p("bad_no_features"), no_features)
    no_points = meta("detector", "x")
    del no_points["preprocess"]["points"]
    save(Shift(), p("bad_no_points"), no_points)
    save(Shift(), p("bad_json"), "{\"contract\": \"pcbench-learned/1\", ")
    save(Shift(), p("no_meta"), None)
    save(ShortScore(), p("bad_shape"), meta("detector", "x"))
    save(NanScore(), p("bad_nan"), meta("detector", "x"))
    save(OneOutput(), p("bad_arity"), meta("detector", "x"))
    save(DescribeKnown(), p("desc_bad_dim"), meta("descriptor", "x", dim=6))
    save(DescribeNan(), p("desc_nan"), meta("descriptor", "x"))
    save(DescribeKnown(), p("desc_as_detector"), meta("detector", "x"))
    save(UpHalf(), p("up_half"), up_meta("tiny_half"))
    save(UpSame(), p("up_bad_shape"), up_meta("x"))
    save(UpNan(), p("up_nan"), up_meta("x"))
    save(UpHalf(), p("up_bad_features"), up_meta("x", features=["nx"]))
    save(UpHalf(), p("up_bad_frame"), up_meta("x", frame="sensor"))
    no_ratio = up_meta("x")
    del no_ratio["up_ratio"]
    save(UpHalf(), p("up_no_ratio"), no_ratio)
    save(UpHalf(), p("up_ratio_one"), up_meta("x", up_ratio=1))
    with open(p("det_shift"), "rb") as f:
        whole = f.read()
    with open(p("corrupt_truncated"), "wb") as f:
        f.write(whole[: len(whole) // 2])
    with open(p("corrupt_random"), "wb") as f:
        f.write(bytes((i * 7919 + 13) % 256 for i in range(4096)))
    with open(os.path.join(out, "done"), "w") as f:
        f.write("ok\n")


if __name__ == "__main__":
    main()
