// Malformed inputs: every error must be a pcb::Error naming the file and the position
// ("line N" for text, "byte N" for binary, "point N" for PCD). Also the NaN/Inf and empty-cloud
// policies.
#include "tests/io_test_util.hpp"

namespace pcb::iotest {
namespace {

// Seven header lines: the data starts on line 8.
const std::string kAsciiHead =
    "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
    "property float z\nend_header\n";

ReadOptions drop_into(ReadReport& report) { return {NonFinitePolicy::drop, false, &report}; }

using IoPlyErrors = IoTest;

TEST_F(IoPlyErrors, AsciiTruncatedAndWrongCounts) {
    const std::string p = write_file("t.ply", kAsciiHead + "1 2 3\n4 5 6\n");
    EXPECT_TRUE(throws_with([&] { read_ply_cloud(p); }, {p, "line 10", "vertex 2 of 3"}));
    const std::string q = write_file("s.ply", kAsciiHead + "1 2 3\n4 5\n7 8 9\n");
    EXPECT_TRUE(throws_with([&] { read_ply_cloud(q); }, {q, "line 9", "too few values"}));
    const std::string r = write_file("x.ply", kAsciiHead + "1 2 3\n4 5 6\n7 8 9\n\n1 1 1\n");
    EXPECT_TRUE(throws_with([&] { read_ply_cloud(r); }, {r, "line 12", "extra data"}));
    const std::string s = write_file("y.ply", kAsciiHead + "1 2 3\n4 5 6 7\n7 8 9\n");
    EXPECT_TRUE(throws_with([&] { read_ply_cloud(s); }, {s, "line 9", "extra value '7'"}));
}

TEST_F(IoPlyErrors, AsciiNonNumericToken) {
    const std::string p = write_file("n.ply", kAsciiHead + "1 2 3\n4 abc 6\n7 8 9\n");
    EXPECT_TRUE(throws_with([&] { read_ply_cloud(p); }, {p, "line 9", "'abc'"}));
}

TEST_F(IoPlyErrors, HeaderProblems) {
    const std::string t = write_file(
        "t.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n1\n");
    EXPECT_TRUE(throws_with([&] { read_ply_cloud(t); }, {t, "line 4", "float128"}));
    const std::string m = write_file("m.ply", "plx\nformat ascii 1.0\nend_header\n");
    EXPECT_TRUE(throws_with([&] { read_ply_cloud(m); }, {m, "not a PLY"}));
    const std::string e = write_file("e.ply", "ply\nformat ascii 1.0\nelement vertex 1\n");
    EXPECT_TRUE(throws_with([&] { read_ply_cloud(e); }, {e, "end_header"}));
    const std::string f = write_file("f.ply", "ply\nformat binary_middle_endian 1.0\nend_header\n");
    EXPECT_TRUE(throws_with([&] { read_ply_cloud(f); }, {f, "line 2", "binary_middle_endian"}));
    const std::string n =
        write_file("n.ply", "ply\nformat ascii 1.0\nelement vertex x\nend_header\n");
    EXPECT_TRUE(throws_with([&] { read_ply_cloud(n); }, {n, "line 3", "'x'"}));
    const std::string z = write_file(
        "z.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n");
    EXPECT_TRUE(throws_with([&] { read_ply_cloud(z); }, {z, "lacks x, y or z"}));
}

// Three float records of 12 bytes; cut so that vertex 2's y has only 2 of its 4 bytes.
TEST_F(IoPlyErrors, BinaryTruncatedNamesOffset) {
    Cloud c;
    c.points = {{1, 2, 3}, {4, 5, 6}, {7, 8, 9}};
    for (PlyFormat f : {PlyFormat::binary_little_endian, PlyFormat::binary_big_endian}) {
        write_ply_cloud(path("full.ply"), c, {f, false});
        const std::string bytes = read_bytes(path("full.ply"));
        const size_t data = bytes.find("end_header\n") + 11;
        const std::string p = write_file("cut.ply", bytes.substr(0, data + 30));
        const std::string at = "byte " + std::to_string(data + 28);
        EXPECT_TRUE(throws_with([&] { read_ply_cloud(p); }, {p, at, "vertex 2 of 3"}));
    }
}

TEST_F(IoPlyErrors, BinaryFaceCountTooLargeAndBadIndex) {
    write_ply_mesh(path("m.ply"), sample_mesh(), {PlyFormat::binary_little_endian, false});
    std::string bytes = read_bytes(path("m.ply"));
    const std::string good = bytes;
    bytes.replace(bytes.find("element face 2"), 14, "element face 3");
    const std::string p = write_file("more.ply", bytes);
    EXPECT_TRUE(throws_with([&] { read_ply_mesh(p); }, {p, "byte", "face 2 of 3"}));
    // Last face's last index (final 4 bytes) -> 9, beyond the 4 vertices.
    std::string bad = good;
    const int32_t nine = 9;
    std::memcpy(&bad[bad.size() - 4], &nine, 4);
    const size_t face1 = bad.size() - 13;  // uchar count + 3 int32
    const std::string q = write_file("bad.ply", bad);
    EXPECT_TRUE(throws_with([&] { read_ply_mesh(q); },
                            {q, "byte " + std::to_string(face1), "face 1", "index 9"}));
}

TEST_F(IoPlyErrors, AsciiBadFaceIndex) {
    const std::string p = write_file("f.ply",
                                     "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                     "property float y\nproperty float z\nelement face 1\n"
                                     "property list uchar int vertex_indices\nend_header\n"
                                     "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n");
    EXPECT_TRUE(throws_with([&] { read_ply_mesh(p); }, {p, "line 13", "index 3"}));
    const std::string q = write_file("n.ply", kAsciiHead + "0 0 0\n1 0 0\n0 1 0\n");
    EXPECT_TRUE(throws_with([&] { read_ply_mesh(q); }, {q, "no faces"}));
}

TEST_F(IoPlyErrors, NonFiniteAsciiRejectAndDrop) {
    const std::string p = write_file("nan.ply", kAsciiHead + "1 2 3\nnan 0 0\n7 inf 9\n");
    EXPECT_TRUE(throws_with([&] { read_ply_cloud(p); }, {p, "line 9", "non-finite"}));
    ReadReport report;
    const Cloud c = read_ply_cloud(p, drop_into(report));
    ASSERT_EQ(c.size(), 1u);
    EXPECT_EQ(c.points[0], Vec3f(1, 2, 3));
    EXPECT_EQ(report.dropped_nonfinite, 2u);
    EXPECT_EQ(report.points_read, 3u);
    const std::string big = write_file("big.ply", kAsciiHead + "1 2 3\n1 2 1e39\n4 5 6\n");
    EXPECT_TRUE(throws_with([&] { read_ply_cloud(big); }, {big, "line 9", "non-finite"}));
    EXPECT_TRUE(throws_with([&] { read_ply_mesh(p); }, {p, "line 9", "non-finite"}));
}

TEST_F(IoPlyErrors, NonFiniteBinaryRejectAndDrop) {
    Cloud c = sample_cloud(true, true, true);
    c.points[1].y() = std::numeric_limits<float>::quiet_NaN();
    c.points[2].x() = -std::numeric_limits<float>::infinity();
    write_ply_cloud(path("nan.ply"), c, {PlyFormat::binary_big_endian, true});
    const std::string bytes = read_bytes(path("nan.ply"));
    const size_t record = 3 * 8 + 3 * 8 + 3 + 4;
    const size_t at = bytes.find("end_header\n") + 11 + record;
    const std::string p = path("nan.ply");
    EXPECT_TRUE(throws_with([&] { read_cloud(p); }, {p, "byte " + std::to_string(at)}));
    ReadReport report;
    const Cloud kept = read_cloud(p, drop_into(report));
    EXPECT_EQ(report.dropped_nonfinite, 2u);
    ASSERT_EQ(kept.size(), 1u);
    EXPECT_EQ(kept.points[0], c.points[0]);
    EXPECT_EQ(kept.intensity[0], c.intensity[0]);
}

TEST_F(IoPlyErrors, EmptyCloud) {
    const std::string p =
        write_file("e.ply",
                   "ply\nformat binary_little_endian 1.0\nelement vertex 0\nproperty float x\n"
                   "property float y\nproperty float z\nend_header\n");
    EXPECT_TRUE(throws_with([&] { read_cloud(p); }, {p, "empty cloud"}));
    ReadOptions allow;
    allow.allow_empty = true;
    EXPECT_TRUE(read_cloud(p, allow).empty());
    const std::string n = write_file("n.ply", kAsciiHead + "nan 0 0\nnan 1 1\ninf 2 2\n");
    ReadReport report;
    EXPECT_TRUE(throws_with([&] { read_cloud(n, drop_into(report)); }, {n, "empty cloud"}));
}

// --- XYZ ---

using IoXyzErrors = IoTest;

TEST_F(IoXyzErrors, ColumnsTokensNonFiniteEmpty) {
    const std::string c = write_file("c.xyz", "# h\n1 2 3\n4 5 6 0 0 1\n");
    EXPECT_TRUE(throws_with([&] { read_xyz(c); }, {c, "line 3", "found 6"}));
    const std::string f = write_file("f.xyz", "\n1 2 3 4\n");
    EXPECT_TRUE(throws_with([&] { read_xyz(f); }, {f, "line 2", "found 4"}));
    const std::string t = write_file("t.xyz", "1 2 3\n1 2 3x\n");
    EXPECT_TRUE(throws_with([&] { read_xyz(t); }, {t, "line 2", "'3x'"}));
    const std::string n = write_file("n.xyz", "1 2 3\n-inf 2 3\n4 NaN 6\n7 8 9\n");
    EXPECT_TRUE(throws_with([&] { read_xyz(n); }, {n, "line 2", "non-finite"}));
    ReadReport report;
    const Cloud kept = read_xyz(n, drop_into(report));
    EXPECT_EQ(report.dropped_nonfinite, 2u);
    ASSERT_EQ(kept.size(), 2u);
    EXPECT_EQ(kept.points[1], Vec3f(7, 8, 9));
    const std::string e = write_file("e.xyz", "# nothing\n\n");
    EXPECT_TRUE(throws_with([&] { read_xyz(e); }, {e, "empty cloud"}));
}

// --- OFF / OBJ ---

using IoMeshErrors = IoTest;

TEST_F(IoMeshErrors, Off) {
    const std::string head = "OFF\n3 1 0\n";
    auto off = [&](const std::string& name, const std::string& body) {
        return write_file(name, head + body);
    };
    const std::string v = off("v.off", "0 0 0\n1 0 0\n");
    EXPECT_TRUE(throws_with([&] { read_off(v); }, {v, "line 5", "vertex 2 of 3"}));
    const std::string f = off("f.off", "0 0 0\n1 0 0\n0 1 0\n");
    EXPECT_TRUE(throws_with([&] { read_off(f); }, {f, "line 6", "face 0 of 1"}));
    const std::string i = off("i.off", "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n");
    EXPECT_TRUE(throws_with([&] { read_off(i); }, {i, "line 6", "index 3"}));
    const std::string k = off("k.off", "0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n");
    EXPECT_TRUE(throws_with([&] { read_off(k); }, {k, "line 6", "declares 4"}));
    const std::string t = off("t.off", "0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n");
    EXPECT_TRUE(throws_with([&] { read_off(t); }, {t, "line 4", "'zero'"}));
    const std::string n = off("n.off", "0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n");
    EXPECT_TRUE(throws_with([&] { read_off(n); }, {n, "line 4", "non-finite"}));
    const std::string x = off("x.off", "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 2\n");
    EXPECT_TRUE(throws_with([&] { read_off(x); }, {x, "line 7", "extra data"}));
    const std::string h = write_file("h.off", "XOFF\n3 1 0\n");
    EXPECT_TRUE(throws_with([&] { read_off(h); }, {h, "not an OFF"}));
    const std::string g = write_file("g.off", "OFF3x 1 0\n");
    EXPECT_TRUE(throws_with([&] { read_off(g); }, {g, "not an OFF"}));
    const std::string z = write_file("z.off", "OFF\n0 0 0\n");
    EXPECT_TRUE(throws_with([&] { read_off(z); }, {z, "no vertices"}));
    const std::string c = write_file("c.off", "OFF\n3 x 0\n");
    EXPECT_TRUE(throws_with([&] { read_off(c); }, {c, "line 2", "'x'"}));
}

TEST_F(IoMeshErrors, Obj) {
    const std::string verts = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    const std::string r = write_file("r.obj", verts + "f 1 2 3\nf 1 2 4\n");
    EXPECT_TRUE(throws_with([&] { read_obj(r); }, {r, "line 5", "index 4"}));
    const std::string z = write_file("z.obj", verts + "f 0 1 2\n");
    EXPECT_TRUE(throws_with([&] { read_obj(z); }, {z, "line 4", "index 0"}));
    const std::string n = write_file("n.obj", verts + "f -1 -2 -4\n");
    EXPECT_TRUE(throws_with([&] { read_obj(n); }, {n, "line 4", "index -4"}));
    const std::string t = write_file("t.obj", "v 0 0 0\nv 1 x 0\n");
    EXPECT_TRUE(throws_with([&] { read_obj(t); }, {t, "line 2", "'x'"}));
    const std::string s = write_file("s.obj", verts + "f 1/1 2/x/2 q\n");
    EXPECT_TRUE(throws_with([&] { read_obj(s); }, {s, "line 4", "'q'"}));
    const std::string i = write_file("i.obj", "v 0 0 inf\n");
    EXPECT_TRUE(throws_with([&] { read_obj(i); }, {i, "line 1", "non-finite"}));
    const std::string two = write_file("two.obj", verts + "f 1 2\n");
    EXPECT_TRUE(throws_with([&] { read_obj(two); }, {two, "line 4", "at least 3"}));
    const std::string nf = write_file("nf.obj", verts);
    EXPECT_TRUE(throws_with([&] { read_obj(nf); }, {nf, "no faces"}));
}

// --- KITTI / PCD ---

using IoBinErrors = IoTest;

TEST_F(IoBinErrors, KittiSizeNonFiniteEmpty) {
    std::string b;
    for (int i = 0; i < 8; ++i) put_le(b, 1.f);
    const std::string p = write_file("p.bin", b + "abcde");
    EXPECT_TRUE(throws_with([&] { read_kitti_bin(p); }, {p, "byte 32", "multiple of 16"}));
    std::string nan = b;
    const float q = std::numeric_limits<float>::quiet_NaN();
    std::memcpy(&nan[16 + 8], &q, 4);
    const std::string n = write_file("n.bin", nan);
    EXPECT_TRUE(throws_with([&] { read_kitti_bin(n); }, {n, "byte 16", "non-finite"}));
    ReadReport report;
    EXPECT_EQ(read_kitti_bin(n, drop_into(report)).size(), 1u);
    EXPECT_EQ(report.dropped_nonfinite, 1u);
    const std::string e = write_file("e.bin", "");
    EXPECT_TRUE(throws_with([&] { read_kitti_bin(e); }, {e, "empty cloud"}));
}

TEST_F(IoBinErrors, PcdGarbageAndMissing) {
    const std::string g = write_file("g.pcd", "this is not a pcd file\n");
    EXPECT_TRUE(throws_with([&] { read_pcd(g); }, {g, "PCD"}));
    // A corrupt count must fail fast, not make PCL allocate ~1 TB.
    const std::string h =
        write_file("huge.pcd",
                   "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
                   "WIDTH 99999999999\nHEIGHT 1\nPOINTS 99999999999\nDATA binary\n");
    EXPECT_TRUE(throws_with([&] { read_pcd(h); }, {h, "claims"}));
    // PCL reads "COUNTz" as COUNT and allocated its huge count (fuzz/regressions/pcd/oom-7499...).
    const std::string z =
        write_file("countz.pcd",
                   "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNTz 1 122222222222 1\n"
                   "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
    EXPECT_TRUE(
        throws_with([&] { read_pcd(z); }, {z, "line 5", "'COUNTz' is not a header keyword"}));
    const std::string m = path("missing.pcd");
    EXPECT_TRUE(throws_with([&] { read_cloud(m); }, {m, "cannot open"}));
}

// --- IoDispatch and missing files ---

using IoDispatch = IoTest;

TEST_F(IoDispatch, UnknownExtensionListsSupported) {
    const std::string p = write_file("a.foo", "1 2 3\n");
    EXPECT_TRUE(throws_with([&] { read_cloud(p); }, {p, "'.foo'", ".ply .xyz .txt .bin .pcd"}));
    EXPECT_TRUE(throws_with([&] { write_cloud(p, sample_cloud(0, 0, 0)); }, {p, "'.foo'"}));
    EXPECT_TRUE(throws_with([&] { read_mesh(p); }, {p, ".off .obj .ply"}));
    EXPECT_TRUE(throws_with([&] { write_mesh(p, sample_mesh()); }, {p, ".off .obj .ply"}));
    const std::string none = write_file("noext", "");
    EXPECT_TRUE(throws_with([&] { read_cloud(none); }, {none, "(none)"}));
}

TEST_F(IoDispatch, MissingFilesAndDirectories) {
    for (const char* name : {"m.ply", "m.xyz", "m.txt", "m.bin", "m.pcd"}) {
        const std::string p = path(name);
        EXPECT_TRUE(throws_with([&] { read_cloud(p); }, {p, "cannot open"})) << name;
    }
    for (const char* name : {"m.ply", "m.off", "m.obj"}) {
        const std::string p = path(name);
        EXPECT_TRUE(throws_with([&] { read_mesh(p); }, {p, "cannot open"})) << name;
    }
    fs::create_directories(path("d.xyz"));
    EXPECT_TRUE(throws_with([&] { read_cloud(path("d.xyz")); }, {path("d.xyz"), "directory"}));
}

TEST_F(IoDispatch, WritersRejectInconsistentClouds) {
    Cloud c = sample_cloud(true, false, false);
    c.normals.pop_back();
    for (const char* name : {"w.ply", "w.xyz", "w.bin", "w.pcd"}) {
        const std::string p = path(name);
        EXPECT_TRUE(throws_with([&] { write_cloud(p, c); }, {p, "normals"})) << name;
        EXPECT_FALSE(fs::exists(p)) << name;
    }
}

}  // namespace
}  // namespace pcb::iotest
