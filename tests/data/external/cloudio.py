"""Tiny readers/writers for the test scripts of tests/test_external.cpp (pure python3).

read_cloud(path) -> (names, rows): the property names and one list of strings per point, from an
ASCII PLY (as pcbench writes {input} with input_format=ply) or an .xyz file (x y z [nx ny nz]).
"""


def read_cloud(path):
    with open(path) as f:
        lines = f.read().splitlines()
    if not path.endswith(".ply"):
        rows = [l.split() for l in lines if l.strip() and not l.startswith("#")]
        names = ["x", "y", "z", "nx", "ny", "nz"][: len(rows[0])] if rows else ["x", "y", "z"]
        return names, rows
    if lines[1] != "format ascii 1.0":
        raise SystemExit(path + ": expected an ASCII PLY")
    names, count, i = [], 0, 0
    while lines[i] != "end_header":
        t = lines[i].split()
        if t[:2] == ["element", "vertex"]:
            count = int(t[2])
        elif t and t[0] == "property":
            names.append(t[-1])
        i += 1
    return names, [l.split() for l in lines[i + 1 : i + 1 + count]]


def xyz(names, row):
    return [float(row[names.index(c)]) for c in "xyz"]


def write_ply(path, names, rows, types):
    with open(path, "w") as f:
        f.write("ply\nformat ascii 1.0\nelement vertex %d\n" % len(rows))
        for n in names:
            f.write("property %s %s\n" % (types.get(n, "float"), n))
        f.write("end_header\n")
        for r in rows:
            f.write(" ".join(r) + "\n")


def ply_types(path):
    """Property name -> type of an ASCII PLY header."""
    types = {}
    with open(path) as f:
        for line in f:
            t = line.split()
            if t and t[0] == "property":
                types[t[-1]] = t[1]
            if line.startswith("end_header"):
                break
    return types
