"""Reads the PLY files `pcbench dataset --export` and `pcbench apply` write (binary little
endian or ASCII, scalar vertex properties), with numpy only."""
import numpy as np

_TYPES = {"float": "<f4", "float32": "<f4", "double": "<f8", "float64": "<f8",
          "uchar": "u1", "uint8": "u1", "char": "i1", "int8": "i1", "ushort": "<u2",
          "uint16": "<u2", "short": "<i2", "int16": "<i2", "uint": "<u4", "uint32": "<u4",
          "int": "<i4", "int32": "<i4"}


def _read_vertices(path):
    """{property name: array} of the vertex element."""
    with open(path, "rb") as f:
        if f.readline().strip() != b"ply":
            raise ValueError(f"{path}: not a PLY file (first line is not 'ply')")
        fmt, props, count, in_vertex = None, [], None, False
        while True:
            line = f.readline()
            if not line:
                raise ValueError(f"{path}: header has no end_header")
            words = line.decode("ascii", "replace").split()
            if not words:
                continue
            if words[0] == "format":
                fmt = words[1]
            elif words[0] == "element":
                in_vertex = words[1] == "vertex"
                if in_vertex:
                    count = int(words[2])
            elif words[0] == "property" and in_vertex:
                if words[1] == "list":
                    raise ValueError(f"{path}: list property in the vertex element")
                props.append((words[2], _TYPES[words[1]]))
            elif words[0] == "end_header":
                break
        if count is None:
            raise ValueError(f"{path}: no vertex element")
        if fmt == "binary_little_endian":
            data = np.frombuffer(f.read(count * np.dtype(props).itemsize), dtype=np.dtype(props),
                                 count=count)
            return {name: data[name] for name, _ in props}
        if fmt == "ascii":
            rows = np.loadtxt(f, max_rows=count, ndmin=2)
            return {name: rows[:, i] for i, (name, _) in enumerate(props)}
        raise ValueError(f"{path}: unsupported PLY format {fmt}")


def read_ply_props(path, names):
    """Named vertex properties of a PLY file as a float32 [N, len(names)] array."""
    data = _read_vertices(path)
    missing = [n for n in names if n not in data]
    if missing:
        raise ValueError(f"{path}: no vertex property {missing[0]}")
    return np.stack([data[n] for n in names], axis=1).astype(np.float32)


def read_ply_xyz(path):
    """The vertex positions of a PLY file as a float32 [N,3] array."""
    return read_ply_props(path, ["x", "y", "z"])
