"""external_upsampler test: ceil(ratio) copies of every point, each but the first jittered by a
seeded uniform offset in [-jitter, jitter]^3. usage: upsample_jitter.py INPUT OUTPUT.xyz RATIO
SEED [JITTER=0.001]"""
import math
import random
import sys

from cloudio import read_cloud, xyz

names, rows = read_cloud(sys.argv[1])
ratio, rng = float(sys.argv[3]), random.Random(int(sys.argv[4]))
jitter = float(sys.argv[5]) if len(sys.argv) > 5 else 0.001
copies = int(math.ceil(ratio))
with open(sys.argv[2], "w") as f:
    for row in rows:
        p = xyz(names, row)
        for c in range(copies):
            q = [v + (rng.uniform(-jitter, jitter) if c else 0.0) for v in p]
            f.write("%.9g %.9g %.9g\n" % tuple(q))
