"""external_filter test: keeps points 0, 2, 4, ... of {input} with every field, as ASCII PLY.
usage: every_second.py INPUT.ply OUTPUT.ply"""
import sys

from cloudio import ply_types, read_cloud, write_ply

names, rows = read_cloud(sys.argv[1])
write_ply(sys.argv[2], names, rows[::2], ply_types(sys.argv[1]))
