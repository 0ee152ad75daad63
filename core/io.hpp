// Readers and writers for clouds and meshes. The format comes from the file extension:
//   clouds: .ply (ascii, binary_little_endian, binary_big_endian), .xyz/.txt (3 or 6 columns:
//           x y z [nx ny nz]), .bin (KITTI velodyne: float32 x y z reflectance), .pcd (via PCL)
//   meshes: .off, .obj, .ply (vertex + face elements)
// Every error is a pcb::Error naming the file and the position:
//   "<path>: line <N>: <what>"       text (ascii PLY, XYZ, OFF, OBJ; lines count from 1)
//   "<path>: byte <offset>: <what>"  binary (binary PLY, KITTI .bin; offset from the file start)
//   "<path>: point <index>: <what>"  PCD (read through PCL, which exposes no offsets)
//   "<path>: <what>"                 whole-file problems (cannot open, bad magic, empty cloud)
// Ascii PLY holds one record per line; data after the last element is an error (binary PLY
// tolerates trailing padding bytes).
//
// Non-finite coordinates (NaN/Inf, including text values beyond the float range): policy
// `reject` (default) throws at the first one, naming its line, byte offset (of the record) or
// point index; policy `drop` removes those points and reports how many in ReadReport. Only x y z
// are checked. Mesh readers always reject non-finite vertices, and meshes without vertices or
// triangles. An empty cloud (no points after the policy) is an error unless
// ReadOptions::allow_empty.
#pragma once

#include <string>

#include "core/types.hpp"

namespace pcb {

enum class NonFinitePolicy { reject, drop };
/// "reject" / "drop" (the CLI's --non-finite and the loaders' `non_finite` parameter).
NonFinitePolicy non_finite_policy(const std::string& name);

struct ReadReport {
    size_t points_read = 0;        // points in the file
    size_t dropped_nonfinite = 0;  // points removed by NonFinitePolicy::drop
};

struct ReadOptions {
    NonFinitePolicy non_finite = NonFinitePolicy::reject;
    bool allow_empty = false;
    ReadReport* report = nullptr;  // filled when not null
};

enum class PlyFormat { ascii, binary_little_endian, binary_big_endian };

struct WriteOptions {
    PlyFormat ply_format = PlyFormat::binary_little_endian;
    bool ply_double = false;  // write PLY coordinates (and normals) as double instead of float
};

/// Reads a cloud, dispatching on the extension.
Cloud read_cloud(const std::string& path, const ReadOptions& options = {});
/// Writes a cloud, dispatching on the extension (.ply, .xyz/.txt, .bin, .pcd). The file is
/// written to a temporary name and renamed into place.
void write_cloud(const std::string& path, const Cloud& cloud, const WriteOptions& options = {});

/// Reads a triangle mesh (.off, .obj, .ply); polygons are fan-triangulated.
Mesh read_mesh(const std::string& path);
/// Writes a triangle mesh (.off, .obj, .ply).
void write_mesh(const std::string& path, const Mesh& mesh, const WriteOptions& options = {});

// Format-specific entry points (used by the dispatchers and by tests).
Cloud read_ply_cloud(const std::string& path, const ReadOptions& options = {});
Mesh read_ply_mesh(const std::string& path);
void write_ply_cloud(const std::string& path, const Cloud& cloud, const WriteOptions& options = {});
void write_ply_mesh(const std::string& path, const Mesh& mesh, const WriteOptions& options = {});
Cloud read_xyz(const std::string& path, const ReadOptions& options = {});
void write_xyz(const std::string& path, const Cloud& cloud);
Mesh read_off(const std::string& path);
void write_off(const std::string& path, const Mesh& mesh);
Mesh read_obj(const std::string& path);
void write_obj(const std::string& path, const Mesh& mesh);
Cloud read_kitti_bin(const std::string& path, const ReadOptions& options = {});
void write_kitti_bin(const std::string& path, const Cloud& cloud);
Cloud read_pcd(const std::string& path, const ReadOptions& options = {});  // core/io_pcd.cpp (PCL)
void write_pcd(const std::string& path, const Cloud& cloud);               // binary PCD via PCL

}  // namespace pcb
