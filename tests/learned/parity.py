#!/usr/bin/python3
"""Python side of the Python-vs-C++ parity test of a committed model
(tests/test_learned_parity.cpp): `parity.py MODEL DIR` reads DIR/<input>.bin (float32, shapes in
DIR/shapes.json, in the contract's input order), runs MODEL with torch, and writes each output
as DIR/out<i>.bin (float32) and its shape into DIR/out_shapes.json."""
import json
import os
import sys

import numpy as np
import torch


def main():
    model_path, folder = sys.argv[1], sys.argv[2]
    torch.set_num_threads(1)
    extra = {"pcbench.json": ""}
    model = torch.jit.load(model_path, _extra_files=extra)
    with open(os.path.join(folder, "shapes.json")) as f:
        shapes = json.load(f)
    inputs = [torch.from_numpy(np.fromfile(os.path.join(folder, name + ".bin"),
                                           dtype="<f4").reshape(shape))
              for name, shape in shapes]
    with torch.inference_mode():
        out = model(*inputs)
    outs = list(out) if isinstance(out, tuple) else [out]
    for i, o in enumerate(outs):
        o.contiguous().numpy().astype("<f4").tofile(os.path.join(folder, f"out{i}.bin"))
    with open(os.path.join(folder, "out_shapes.json"), "w") as f:
        json.dump([list(o.shape) for o in outs], f)


if __name__ == "__main__":
    main()
