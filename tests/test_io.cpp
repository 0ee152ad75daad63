// Round trips for every format and variant, files composed by hand (so the readers are not only
// checked against our own writers), and the published peer data. Malformed inputs:
// tests/test_io_errors.cpp.
#include <tuple>

#include "tests/io_test_util.hpp"
#include "tests/metric_test_util.hpp"

namespace pcb::iotest {
namespace {

// --- PLY clouds: every encoding x float/double x optional-field combination ---

using PlyCase = std::tuple<PlyFormat, bool, int>;  // format, double, field mask (n=1 c=2 i=4)

class IoPlyRoundTrip : public IoTest, public ::testing::WithParamInterface<PlyCase> {};

TEST_P(IoPlyRoundTrip, ExactValues) {
    const auto [format, dbl, mask] = GetParam();
    const Cloud in = sample_cloud(mask & 1, mask & 2, mask & 4);
    const std::string p = path("cloud.ply");
    write_cloud(p, in, {format, dbl});
    const std::string bytes = read_bytes(p);
    EXPECT_NE(bytes.find(dbl ? "property double x" : "property float x"), std::string::npos);
    ReadReport report;
    ReadOptions options;
    options.report = &report;
    expect_same(read_cloud(p, options), in);
    EXPECT_EQ(report.points_read, 3u);
    EXPECT_EQ(report.dropped_nonfinite, 0u);
}

INSTANTIATE_TEST_SUITE_P(AllVariants, IoPlyRoundTrip,
                         ::testing::Combine(::testing::Values(PlyFormat::ascii,
                                                              PlyFormat::binary_little_endian,
                                                              PlyFormat::binary_big_endian),
                                            ::testing::Bool(), ::testing::Range(0, 8)));

class IoPlyMeshRoundTrip : public IoTest, public ::testing::WithParamInterface<PlyCase> {};

TEST_P(IoPlyMeshRoundTrip, ExactValues) {
    const auto [format, dbl, unused] = GetParam();
    (void)unused;
    const std::string p = path("mesh.ply");
    write_mesh(p, sample_mesh(), {format, dbl});
    expect_same(read_mesh(p), sample_mesh());
    EXPECT_EQ(read_cloud(p).size(), 4u);  // a mesh file is also a cloud of its vertices
}

INSTANTIATE_TEST_SUITE_P(AllEncodings, IoPlyMeshRoundTrip,
                         ::testing::Combine(::testing::Values(PlyFormat::ascii,
                                                              PlyFormat::binary_little_endian,
                                                              PlyFormat::binary_big_endian),
                                            ::testing::Bool(), ::testing::Values(0)));

using IoPlyFiles = IoTest;

// Composed byte by byte: mixed types, an element before the vertices, a list property inside
// the vertex element and a face element, all of which must be skipped or read correctly.
std::string big_endian_ply() {
    std::string f =
        "ply\nformat binary_big_endian 1.0\ncomment hand made\nobj_info test\n"
        "element camera 1\nproperty list uint8 int16 junk\nproperty double view\n"
        "element vertex 2\nproperty float32 x\nproperty float y\nproperty float64 z\n"
        "property short s\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
        "property list uchar uint tags\nproperty float nx\nproperty float ny\nproperty float nz\n"
        "property float scalar_intensity\n"
        "element face 1\nproperty uchar flags\nproperty list uint8 uint32 vertex_indices\n"
        "end_header\n";
    put_be<uint8_t>(f, 2), put_be<int16_t>(f, -3), put_be<int16_t>(f, 300), put_be(f, 9.5);
    for (int v = 0; v < 2; ++v) {
        put_be(f, 1.5f + v), put_be(f, -0.1f), put_be(f, 2.0 + v), put_be<int16_t>(f, -7);
        f += static_cast<char>(10 + v), f += static_cast<char>(200), f += static_cast<char>(3);
        put_be<uint8_t>(f, 3);
        for (uint32_t t = 0; t < 3; ++t) put_be(f, t);
        put_be(f, 0.f), put_be(f, 1.f), put_be(f, 0.f), put_be(f, 0.25f * v);
    }
    put_be<uint8_t>(f, 1), put_be<uint8_t>(f, 3);
    for (uint32_t v : {0u, 1u, 1u}) put_be(f, v);
    return f;
}

TEST_F(IoPlyFiles, HandWrittenBigEndian) {
    const Cloud c = read_ply_cloud(write_file("be.ply", big_endian_ply()));
    ASSERT_EQ(c.size(), 2u);
    EXPECT_EQ(c.points[0], Vec3f(1.5f, -0.1f, 2.0f));
    EXPECT_EQ(c.points[1], Vec3f(2.5f, -0.1f, 3.0f));
    EXPECT_EQ(c.normals[1], Vec3f(0.f, 1.f, 0.f));
    EXPECT_TRUE(c.colors[1] == (Rgb8{11, 200, 3}));
    EXPECT_EQ(c.intensity[1], 0.25f);
    const Mesh m = read_ply_mesh(path("be.ply"));
    EXPECT_EQ(m.vertices.size(), 2u);
    ASSERT_EQ(m.triangles.size(), 1u);
    EXPECT_EQ(m.triangles[0], (std::array<int32_t, 3>{0, 1, 1}));
}

TEST_F(IoPlyFiles, AsciiFloatColoursQuadsAndAliases) {
    const std::string p = write_file(
        "a.ply",
        "ply\r\nformat ascii 1.0\r\nelement vertex 4\r\nproperty double x\r\nproperty double y\r\n"
        "property double z\r\nproperty float red\r\nproperty float green\r\nproperty float blue\r\n"
        "property float intensity\r\nelement face 1\r\nproperty list int uint vertex_index\r\n"
        "end_header\r\n0 0 0 1 0 0.5 7\r\n1 0 0 0 1 0 7\r\n\r\n1 1 0 0 0 1 7\r\n"
        "0 1 +0 0.2 0.2 0.2 7\r\n4 0 1 2 3\r\n");
    const Cloud c = read_ply_cloud(p);
    ASSERT_EQ(c.size(), 4u);
    EXPECT_TRUE(c.colors[0] == (Rgb8{255, 0, 128}));
    EXPECT_TRUE(c.colors[3] == (Rgb8{51, 51, 51}));
    EXPECT_EQ(c.intensity[2], 7.f);
    const Mesh m = read_ply_mesh(p);
    ASSERT_EQ(m.triangles.size(), 2u);  // quad fan-triangulated
    EXPECT_EQ(m.triangles[1], (std::array<int32_t, 3>{0, 2, 3}));
    EXPECT_DOUBLE_EQ(m.area(), 1.0);
}

TEST_F(IoPlyFiles, FacesBeforeVertices) {
    const Mesh m = read_ply_mesh(write_file(
        "fv.ply",
        "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\n"
        "element vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
        "3 2 1 0\n0 0 0\n1 0 0\n0 1 0\n"));
    ASSERT_EQ(m.triangles.size(), 1u);
    EXPECT_EQ(m.triangles[0], (std::array<int32_t, 3>{2, 1, 0}));
}

TEST_F(IoPlyFiles, ElementWithoutPropertiesAndHugeCount) {
    // Empty records carry no bytes: a declared count near 2^63 is read at once (the fuzzer's
    // hang), and the vertices after it still arrive.
    std::string f =
        "ply\nformat binary_little_endian 1.0\nelement junk 9000000000000000000\n"
        "element vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
    f += std::string("\0\0\x80\x3f\0\0\0\x40\0\0\x40\x40", 12);  // 1, 2, 3 (float32 LE)
    const Cloud c = read_ply_cloud(write_file("e.ply", f));
    ASSERT_EQ(c.size(), 1u);
    EXPECT_EQ(c.points[0], Vec3f(1.f, 2.f, 3.f));
}

TEST_F(IoPlyFiles, DispatchIgnoresExtensionCase) {
    const Cloud in = sample_cloud(true, false, false);
    write_cloud(path("UP.PLY"), in);
    expect_same(read_cloud(path("UP.PLY")), in);
}

// --- XYZ ---

using IoXyz = IoTest;

TEST_F(IoXyz, RoundTripThreeAndSixColumns) {
    for (bool normals : {false, true}) {
        const Cloud in = sample_cloud(normals, false, false);
        write_cloud(path("c.xyz"), in);
        expect_same(read_cloud(path("c.xyz")), in);
        write_cloud(path("c.txt"), in);
        expect_same(read_cloud(path("c.txt")), in);
    }
}

TEST_F(IoXyz, CommentsBlanksAndCommas) {
    const std::string p =
        write_file("h.xyz", "# header\n\n1,2,3\n  4 5\t6  \r\n# more\n7, 8, 9 # tail\n");
    const Cloud c = read_xyz(p);
    ASSERT_EQ(c.size(), 3u);
    EXPECT_FALSE(c.has_normals());
    EXPECT_EQ(c.points[2], Vec3f(7, 8, 9));
}

// --- OFF / OBJ ---

using IoMeshFiles = IoTest;

TEST_F(IoMeshFiles, OffAndObjRoundTrip) {
    for (const char* name : {"m.off", "m.obj"}) {
        write_mesh(path(name), sample_mesh());
        expect_same(read_mesh(path(name)), sample_mesh());
    }
}

TEST_F(IoMeshFiles, OffCountsOnHeaderLineCommentsAndQuads) {
    const Mesh m = read_off(write_file(
        "q.off", "OFF 4 1 0 # counts here\n# comment\n0 0 0\n1 0 0\n\n1 1 0\n0 1 0\n4 0 1 2 3\n"));
    EXPECT_EQ(m.vertices.size(), 4u);
    ASSERT_EQ(m.triangles.size(), 2u);
    EXPECT_DOUBLE_EQ(m.area(), 1.0);
}

TEST_F(IoMeshFiles, OffVariantsColouredAndGluedCounts) {
    // COFF: RGBA after each vertex and face (the CGAL catalogue's cactus, dino, plane).
    const Mesh c =
        read_off(write_file("c.off",
                            "COFF\n3 1 0\n0 0 0 255 0 0 255\n2 0 0 0 255 0 255\n0 2 0 0 0 255 255\n"
                            "3 0 1 2 10 20 30\n"));
    EXPECT_EQ(c.triangles.size(), 1u);
    EXPECT_DOUBLE_EQ(c.area(), 2.0);
    // ModelNet40 glues the counts to the keyword.
    const Mesh g = read_off(write_file("g.off",
                                       "OFF4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n"
                                       "3 0 1 2\n3 0 2 3\n"));
    EXPECT_EQ(g.vertices.size(), 4u);
    EXPECT_DOUBLE_EQ(g.area(), 1.0);
    const Mesh n = read_off(
        write_file("n.off", "NOFF\n3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n"));
    EXPECT_DOUBLE_EQ(n.area(), 0.5);
}

TEST_F(IoMeshFiles, ObjFaceFormsNegativeIndicesAndIgnoredStatements) {
    const Mesh m = read_obj(write_file("f.obj",
                                       "mtllib x.mtl\no thing\ng group\ns 1\nusemtl red\n"
                                       "v 0 0 0 1.0\nv 1 0 0 0.5 0.5 0.5\nv 1 1 0\nv 0 1 0\n"
                                       "vn 0 0 1\nvt 0 0\nvt 1 0\n"
                                       "f 1/1/1 2/2/1 3//1 4/1\n"
                                       "f -4 -3 -1\n"));
    ASSERT_EQ(m.triangles.size(), 3u);
    EXPECT_EQ(m.triangles[0], (std::array<int32_t, 3>{0, 1, 2}));
    EXPECT_EQ(m.triangles[1], (std::array<int32_t, 3>{0, 2, 3}));
    EXPECT_EQ(m.triangles[2], (std::array<int32_t, 3>{0, 1, 3}));
}

// --- KITTI ---

using IoKitti = IoTest;

TEST_F(IoKitti, RoundTripWithAndWithoutIntensity) {
    const Cloud in = sample_cloud(false, false, true);
    write_cloud(path("s.bin"), in);
    EXPECT_EQ(fs::file_size(path("s.bin")), 48u);
    expect_same(read_cloud(path("s.bin")), in);
    write_kitti_bin(path("n.bin"), sample_cloud(false, false, false));
    const Cloud back = read_kitti_bin(path("n.bin"));
    EXPECT_EQ(back.intensity, std::vector<float>(3, 0.f));
}

TEST_F(IoKitti, HandWrittenLittleEndian) {
    std::string b;
    for (float v : {1.f, 2.f, 3.f, 0.5f, -1.f, -2.f, -3.f, 0.25f}) put_le(b, v);
    const Cloud c = read_kitti_bin(write_file("h.bin", b));
    ASSERT_EQ(c.size(), 2u);
    EXPECT_EQ(c.points[1], Vec3f(-1, -2, -3));
    EXPECT_EQ(c.intensity[1], 0.25f);
}

// --- PCD ---

using IoPcd = IoTest;

TEST_F(IoPcd, RoundTripAllFieldCombinations) {
    for (int mask = 0; mask < 8; ++mask) {
        const Cloud in = sample_cloud(mask & 1, mask & 2, mask & 4);
        write_cloud(path("c.pcd"), in);
        expect_same(read_cloud(path("c.pcd")), in);
    }
    for (const auto& e : fs::directory_iterator(dir_))  // no temporaries left behind
        EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos);
}

const char* kNanPcd =
    "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z intensity rgb\nSIZE 4 4 4 2 4\nTYPE F F F U U\n"
    "COUNT 1 1 1 1 1\nWIDTH 2\nHEIGHT 2\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA ascii\n"
    "1 2 3 7 16711680\nnan nan nan 0 0\n4 5 6 9 65280\n7 inf 8 1 255\n";

TEST_F(IoPcd, HandWrittenOrganizedAsciiWithNaN) {
    const std::string p = write_file("nan.pcd", kNanPcd);
    ReadReport report;
    ReadOptions drop{NonFinitePolicy::drop, false, &report};
    const Cloud c = read_pcd(p, drop);
    ASSERT_EQ(c.size(), 2u);
    EXPECT_EQ(report.points_read, 4u);
    EXPECT_EQ(report.dropped_nonfinite, 2u);
    EXPECT_EQ(c.points[1], Vec3f(4, 5, 6));
    EXPECT_EQ(c.intensity[1], 9.f);
    EXPECT_TRUE(c.colors[0] == (Rgb8{255, 0, 0}));
    EXPECT_TRUE(c.colors[1] == (Rgb8{0, 255, 0}));
    EXPECT_TRUE(throws_with([&] { read_pcd(p); }, {p, "point 1", "non-finite"}));
}

TEST_F(IoPcd, HandWrittenMixedTypesRgbaAndNormals) {
    const std::string p =
        write_file("mixed.pcd",
                   "VERSION .7\nFIELDS x y z normal_x normal_y normal_z rgba intensity\n"
                   "SIZE 8 8 8 4 4 4 4 1\nTYPE F F F F F F U I\nCOUNT 1 1 1 1 1 1 1 1\nWIDTH 2\n"
                   "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n"
                   "0.1 0.2 0.3 0 0 1 4278255360 -5\n1 2 3 1 0 0 4294967295 100\n");
    const Cloud c = read_pcd(p);
    ASSERT_EQ(c.size(), 2u);
    EXPECT_EQ(c.points[0], Vec3f(0.1f, 0.2f, 0.3f));
    EXPECT_EQ(c.normals[1], Vec3f(1, 0, 0));
    EXPECT_TRUE(c.colors[0] == (Rgb8{0, 255, 0}));
    EXPECT_TRUE(c.colors[1] == (Rgb8{255, 255, 255}));
    EXPECT_EQ(c.intensity[0], -5.f);
}

TEST_F(IoPcd, EmptyCloudRoundTrip) {
    write_pcd(path("e.pcd"), Cloud{});
    ReadOptions allow;
    allow.allow_empty = true;
    EXPECT_TRUE(read_pcd(path("e.pcd"), allow).empty());
    EXPECT_TRUE(throws_with([&] { read_pcd(path("e.pcd")); }, {path("e.pcd"), "empty cloud"}));
}

// --- Published peer data (tests/data/peers) ---

using test::peer;

TEST(IoPeerData, PuganFandiskOff) {
    const std::string p = peer("pugan_fandisk.off");
    ASSERT_TRUE(fs::exists(p)) << "peer data file missing: " << p;
    const Mesh m = read_mesh(p);
    EXPECT_EQ(m.vertices.size(), 2731u);
    EXPECT_EQ(m.triangles.size(), 5458u);
    EXPECT_EQ(m.vertices[0], Vec3f(-0.525153f, 0.140874f, 0.261636f));
    EXPECT_EQ(m.triangles.back(), (std::array<int32_t, 3>{2729, 2730, 1133}));
}

TEST(IoPeerData, ArgcnFandiskInputXyz) {
    const std::string p = peer("argcn_fandisk_in.xyz");
    ASSERT_TRUE(fs::exists(p)) << "peer data file missing: " << p;
    const Cloud c = read_cloud(p);
    EXPECT_EQ(c.size(), 5000u);
    ASSERT_TRUE(c.has_normals());
    EXPECT_EQ(c.points[0], Vec3f(-0.455996f, 0.090676f, -0.170215f));
    EXPECT_EQ(c.normals[0], Vec3f(0.000155f, 0.995135f, -0.098518f));
}

}  // namespace
}  // namespace pcb::iotest
