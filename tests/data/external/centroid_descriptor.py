"""external_descriptor test: per keypoint 'x y z d' with d the distance to the centroid of
{input}; a keypoint with source_index -1 gets a row of nan. usage: centroid_descriptor.py INPUT
KEYPOINTS OUTPUT"""
import math
import sys

from cloudio import read_cloud, xyz

names, rows = read_cloud(sys.argv[1])
pts = [xyz(names, r) for r in rows]
c = [sum(p[k] for p in pts) / len(pts) for k in range(3)]
with open(sys.argv[2]) as f, open(sys.argv[3], "w") as out:
    for line in f:
        x, y, z, s = line.split()
        if int(s) < 0:
            out.write("nan nan nan nan\n")
            continue
        p = [float(x), float(y), float(z)]
        out.write("%.9g %.9g %.9g %.9g\n" % tuple(p + [math.dist(p, c)]))
