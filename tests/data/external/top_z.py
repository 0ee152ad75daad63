"""external_detector test: the COUNT points with the largest z (ties: lower index first), written
as MODE = indices ('index z'), positions ('x y z z'), indices_plain ('index', strongest first)
or positions_plain ('x y z', strongest first). usage: top_z.py INPUT OUTPUT MODE COUNT"""
import sys

from cloudio import read_cloud, xyz

names, rows = read_cloud(sys.argv[1])
mode, count = sys.argv[3], int(sys.argv[4])
pts = [xyz(names, r) for r in rows]
order = sorted(range(len(pts)), key=lambda i: (-pts[i][2], i))[:count]
with open(sys.argv[2], "w") as f:
    f.write("# top_z.py %s %d\n" % (mode, count))
    for i in order:
        if mode == "indices":
            f.write("%d %s\n" % (i, rows[i][names.index("z")]))
        elif mode == "indices_plain":
            f.write("%d\n" % i)
        else:
            x, y, z = (rows[i][names.index(c)] for c in "xyz")
            f.write("%s %s %s%s\n" % (x, y, z, " " + z if mode == "positions" else ""))
