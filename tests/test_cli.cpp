// The pcbench command line, run as a subprocess (PCB_CLI): help, list, plan, run on an invalid
// manifest, eval and apply on small hand-written .xyz files with values computed by hand.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/registry.hpp"
#include "harness/manifest.hpp"
#include "test_util.hpp"

namespace {

namespace fs = std::filesystem;
using pcb::ojson;

using pcb::test::CommandResult;

/// Each test gets its own folder (pid + test suite + test name), removed afterwards.
class CliTest : public pcb::test::TempDirTest {
protected:
    /// Runs PCB_CLI with `args` (no shell), stdout and stderr captured separately.
    static CommandResult cli(const std::vector<std::string>& args) {
        std::vector<std::string> argv{PCB_CLI};
        argv.insert(argv.end(), args.begin(), args.end());
        return pcb::test::run_command(argv);
    }
};

struct P3 {
    double x, y, z;
};

std::string xyz_text(const std::vector<P3>& pts) {
    std::ostringstream s;
    s.precision(17);
    for (const auto& p : pts) s << p.x << " " << p.y << " " << p.z << "\n";
    return s.str();
}

/// Our own .xyz reader (first three columns), independent of core/io.
std::vector<P3> read_xyz_points(const std::string& file) {
    std::ifstream in(file);
    std::vector<P3> out;
    std::string line;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#') continue;
        std::istringstream ls(line);
        P3 p{};
        if (ls >> p.x >> p.y >> p.z) out.push_back(p);
    }
    return out;
}

bool contains(const std::string& hay, const std::string& needle) {
    return hay.find(needle) != std::string::npos;
}

// Other test files of this binary register test-only entries ("test_..."); the CLI has only the
// library's. Those are skipped when the registry is iterated.
bool test_only(const std::string& name) { return name.rfind("test_", 0) == 0; }

// Names of the catalogue entries `pcbench list` printed: lines "  <name> [...]: doc".
std::set<std::string> listed_names(const std::string& out) {
    std::set<std::string> names;
    std::istringstream lines(out);
    std::string line;
    while (std::getline(lines, line)) {
        if (line.size() < 3 || line.compare(0, 2, "  ") != 0 || line[2] == ' ') continue;
        const size_t end = line.find(" [");
        if (end != std::string::npos) names.insert(line.substr(2, end - 2));
    }
    return names;
}

template <class Map>
std::set<std::string> library_names(const Map& m) {
    std::set<std::string> names;
    for (const auto& kv : m)
        if (!test_only(kv.first)) names.insert(kv.first);
    return names;
}

// A small valid manifest (6 runs); make_plan does not need the mesh data.
const char* kManifest = R"({
    "name": "cli_plan",
    "seed": 3,
    "dataset": {"generator": "mesh_sample",
                "params": {"mesh": "bunny00", "points": 200, "gt_points": 200},
                "grid": {"noise_sigma": [0.0, 0.01]}},
    "stages": {"filter": [
        {"method": "identity"},
        {"method": "voxel_grid_pcl", "params": {"leaf_m": 0.05}},
        {"method": "random_sample", "params": {"points": 50}}
    ]},
    "metrics": ["chamfer_l1_avg", "points_out"]
})";

// ---------------------------------------------------------------------------------------------

using CliHelp = CliTest;

TEST_F(CliHelp, ListsSubcommands) {
    const CommandResult r = cli({"--help"});
    EXPECT_EQ(r.status, 0) << r.output;
    for (const char* sub : {"list", "plan", "run", "report", "compare", "apply", "eval", "dataset"})
        EXPECT_TRUE(contains(r.out, sub)) << sub << "\n" << r.out;
}

TEST_F(CliHelp, NoSubcommandIsAnError) {
    const CommandResult r = cli({});
    EXPECT_NE(r.status, 0) << r.output;
}

// ---------------------------------------------------------------------------------------------

using CliList = CliTest;

TEST_F(CliList, MethodsWithEveryParameterDoc) {
    const CommandResult r = cli({"list", "methods"});
    ASSERT_EQ(r.status, 0) << r.output;
    const auto& reg = pcb::Registry::get();
    ASSERT_FALSE(reg.methods().empty());
    EXPECT_EQ(listed_names(r.out), library_names(reg.methods())) << r.out;
    for (const auto& [name, m] : reg.methods()) {
        if (test_only(name)) continue;
        EXPECT_TRUE(contains(r.out, name)) << name;
        EXPECT_TRUE(contains(r.out, m.doc)) << name;
        for (const auto& p : m.params) {
            EXPECT_TRUE(contains(r.out, p.name)) << name << "." << p.name;
            EXPECT_TRUE(contains(r.out, p.doc)) << name << "." << p.name;
        }
    }
    EXPECT_FALSE(contains(r.out, "METRICS"));
}

TEST_F(CliList, MetricsWithEveryParameterDoc) {
    const CommandResult r = cli({"list", "metrics"});
    ASSERT_EQ(r.status, 0) << r.output;
    const auto& reg = pcb::Registry::get();
    ASSERT_FALSE(reg.metrics().empty());
    EXPECT_EQ(listed_names(r.out), library_names(reg.metrics())) << r.out;
    for (const auto& [name, m] : reg.metrics()) {
        if (test_only(name)) continue;
        EXPECT_TRUE(contains(r.out, name)) << name;
        EXPECT_TRUE(contains(r.out, m.doc)) << name;
        for (const auto& p : m.params) EXPECT_TRUE(contains(r.out, p.doc)) << name << "." << p.name;
        for (const auto& o : m.outputs) {
            EXPECT_TRUE(contains(r.out, o.name)) << name << " -> " << o.name;
            EXPECT_TRUE(contains(r.out, o.doc)) << name << " -> " << o.name;
        }
    }
    EXPECT_FALSE(contains(r.out, "METHODS"));
}

TEST_F(CliList, DatasetsWithEveryParameterDoc) {
    const CommandResult r = cli({"list", "datasets"});
    ASSERT_EQ(r.status, 0) << r.output;
    const auto& reg = pcb::Registry::get();
    ASSERT_FALSE(reg.datasets().empty());
    EXPECT_EQ(listed_names(r.out), library_names(reg.datasets())) << r.out;
    for (const auto& [name, d] : reg.datasets()) {
        if (test_only(name)) continue;
        EXPECT_TRUE(contains(r.out, name)) << name;
        EXPECT_TRUE(contains(r.out, d.doc)) << name;
        for (const auto& p : d.params) {
            EXPECT_TRUE(contains(r.out, p.name)) << name << "." << p.name;
            EXPECT_TRUE(contains(r.out, p.doc)) << name << "." << p.name;
        }
    }
}

TEST_F(CliList, AllByDefaultAndUnknownCategoryRejected) {
    const CommandResult r = cli({"list"});
    ASSERT_EQ(r.status, 0) << r.output;
    for (const char* head :
         {"FILTERS", "UPSAMPLERS", "DETECTORS", "DESCRIPTORS", "ALIGNERS", "METRICS", "DATASETS"})
        EXPECT_TRUE(contains(r.out, head)) << head;
    EXPECT_NE(cli({"list", "plugins"}).status, 0);
    EXPECT_NE(cli({"list", "metrics", "--format", "md"}).status, 0);  // md lists everything
    EXPECT_NE(cli({"list", "--format", "html"}).status, 0);
}

// One kind at a time: exactly the methods of that kind, under its plural heading.
TEST_F(CliList, OneKindListsExactlyItsMethods) {
    const auto& reg = pcb::Registry::get();
    for (pcb::StageKind kind :
         {pcb::StageKind::filter, pcb::StageKind::upsampler, pcb::StageKind::detector,
          pcb::StageKind::descriptor, pcb::StageKind::aligner}) {
        const CommandResult r = cli({"list", pcb::plural(kind)});
        ASSERT_EQ(r.status, 0) << r.output;
        std::set<std::string> expected;
        for (const auto& [name, m] : reg.methods())
            if (m.kind() == kind && !test_only(name)) expected.insert(name);
        EXPECT_FALSE(expected.empty());
        EXPECT_EQ(listed_names(r.out), expected) << r.out;
    }
}

// ---------------------------------------------------------------------------------------------

using CliPlan = CliTest;

TEST_F(CliPlan, WiringPrintsEveryRunIdOfMakePlan) {
    const std::string m = write_file("m.json", kManifest);
    const CommandResult r = cli({"plan", m});
    ASSERT_EQ(r.status, 0) << r.output;
    const pcb::Plan plan = pcb::make_plan(ojson::parse(kManifest), m);
    ASSERT_EQ(plan.runs.size(), 6u);
    std::set<std::string> expected, printed;
    for (const auto& run : plan.runs) expected.insert(run.run_id);
    std::istringstream lines(r.out);
    std::string line;
    size_t run_lines = 0;
    while (std::getline(lines, line)) {
        if (line.empty() || line[0] == '#') continue;
        ++run_lines;
        printed.insert(line.substr(0, line.find(' ')));
    }
    EXPECT_EQ(printed, expected) << r.out;
    EXPECT_EQ(run_lines, plan.runs.size()) << r.out;
}

TEST_F(CliPlan, WiringJsonLinesCarryIdsAndAxes) {
    const std::string m = write_file("m.json", kManifest);
    const CommandResult r = cli({"plan", m, "--json"});
    ASSERT_EQ(r.status, 0) << r.output;
    const pcb::Plan plan = pcb::make_plan(ojson::parse(kManifest), m);
    std::istringstream lines(r.out);
    std::string line;
    size_t i = 0;
    while (std::getline(lines, line)) {
        if (line.empty()) continue;
        ASSERT_LT(i, plan.runs.size()) << r.out;
        const ojson j = ojson::parse(line);
        EXPECT_EQ(j["run_id"], plan.runs[i].run_id);
        EXPECT_EQ(j["axes"], plan.runs[i].axes);
        ++i;
    }
    EXPECT_EQ(i, plan.runs.size());
}

// An invalid manifest: exit status 2, the message names the file and the JSON pointer, and
// `run` stops before any run (no record under --out).
TEST_F(CliPlan, InvalidManifestExitsWithStatus2) {
    ojson bad = ojson::parse(kManifest);
    bad["stages"]["filter"][1]["params"]["leaf_m"] = 0;
    const std::string m = write_file("bad.json", bad.dump(2));

    const CommandResult p = cli({"plan", m});
    EXPECT_EQ(p.status, 2) << p.output;
    EXPECT_TRUE(contains(p.err, m)) << p.err;
    EXPECT_TRUE(contains(p.err, "/stages/filter/1/params/leaf_m")) << p.err;

    const std::string out = path("results");
    const CommandResult r = cli({"run", m, "--out", out, "--quiet"});
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_TRUE(contains(r.err, m)) << r.err;
    EXPECT_TRUE(contains(r.err, "/stages/filter/1/params/leaf_m")) << r.err;
    EXPECT_FALSE(fs::exists(fs::path(out) / "runs")) << "run created " << out << "/runs";
    if (fs::exists(fs::path(out) / "runs")) {
        for (const auto& e : fs::directory_iterator(fs::path(out) / "runs"))
            EXPECT_NE(e.path().extension(), ".json") << e.path();
    }
}

TEST_F(CliPlan, InvalidJsonExitsWithStatus2) {
    const std::string m = write_file("broken.json", "{\n  \"name\": \"x\",\n  \"seed\": ,\n}\n");
    const CommandResult p = cli({"plan", m});
    EXPECT_EQ(p.status, 2) << p.output;
    EXPECT_TRUE(contains(p.err, m)) << p.err;
    EXPECT_TRUE(contains(p.err, "line 3, column 11")) << p.err;
}

// ---------------------------------------------------------------------------------------------

// P = {(0,0,0), (1,0,0)}, G = {(0,0,0.5)}: d(p,G) = 0.5 and sqrt(1.25); d(g,P) = 0.5.
class CliEvalFiles : public CliTest {
protected:
    void SetUp() override {
        CliTest::SetUp();
        pred_ = write_file("pred.xyz", "0 0 0\n1 0 0\n");
        gt_ = write_file("gt.xyz", "0 0 0.5\n");
    }
    ojson eval_json(const std::string& metric) {
        const CommandResult r = cli({"eval", metric, "--pred", pred_, "--gt", gt_});
        EXPECT_EQ(r.status, 0) << r.output;
        // Exactly one JSON object on stdout.
        ojson j;
        try {
            j = ojson::parse(r.out);
        } catch (const std::exception& e) {
            ADD_FAILURE() << "stdout is not one JSON value: " << e.what() << "\n" << r.out;
            return ojson::object();
        }
        EXPECT_TRUE(j.is_object()) << r.out;
        return j;
    }
    std::string pred_, gt_;
};

TEST_F(CliEvalFiles, ChamferByHand) {
    const ojson j = eval_json("chamfer_l1_avg");
    ASSERT_EQ(j.size(), 1u) << j.dump();
    ASSERT_TRUE(j.contains("chamfer_l1_avg")) << j.dump();
    ASSERT_TRUE(j["chamfer_l1_avg"].is_number()) << j.dump();
    const double expected = 0.5 * ((0.5 + std::sqrt(1.25)) / 2.0 + 0.5);
    EXPECT_NEAR(j["chamfer_l1_avg"].get<double>(), expected, 1e-9);
}

TEST_F(CliEvalFiles, HausdorffByHand) {
    const ojson j = eval_json("hausdorff");
    ASSERT_EQ(j.size(), 1u) << j.dump();
    ASSERT_TRUE(j.contains("hausdorff")) << j.dump();
    EXPECT_NEAR(j["hausdorff"].get<double>(), std::sqrt(1.25), 1e-9);
}

TEST_F(CliEvalFiles, UnknownMetricListsKnownOnes) {
    const CommandResult r = cli({"eval", "chamfer", "--pred", pred_, "--gt", gt_});
    EXPECT_NE(r.status, 0) << r.output;
    EXPECT_TRUE(contains(r.err, "chamfer")) << r.err;
    for (const auto& [name, m] : pcb::Registry::get().metrics()) {
        if (test_only(name)) continue;
        EXPECT_TRUE(contains(r.err, name)) << name << "\n" << r.err;
    }
    EXPECT_TRUE(r.out.empty()) << r.out;
}

TEST_F(CliEvalFiles, UnknownMetricParamIsAnError) {
    const CommandResult r =
        cli({"eval", "chamfer_l1_avg", "--pred", pred_, "--gt", gt_, "--param", "k=3"});
    EXPECT_NE(r.status, 0) << r.output;
    EXPECT_TRUE(contains(r.err, "k")) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
}

// ---------------------------------------------------------------------------------------------

using CliApply = CliTest;

// Two clusters of 4 points, 2 units apart; each lies inside one voxel of edge 1 whether the
// voxels are aligned to the cloud's minimum corner (0.25, 0.25, 0.25) or to multiples of the leaf.
TEST_F(CliApply, VoxelGridGivesClusterCentroids) {
    std::vector<P3> pts;
    const P3 a[] = {{0.25, 0.25, 0.25}, {0.75, 0.25, 0.25}, {0.25, 0.75, 0.25}, {0.25, 0.25, 0.75}};
    for (const auto& p : a) pts.push_back(p);
    for (const auto& p : a) pts.push_back({p.x + 2, p.y + 2, p.z + 2});
    const std::string in = write_file("in.xyz", xyz_text(pts)), out = path("out.xyz");
    const CommandResult r = cli({"apply", "voxel_grid_pcl", in, out, "--param", "leaf_m=1.0"});
    ASSERT_EQ(r.status, 0) << r.output;
    std::vector<P3> got = read_xyz_points(out);
    ASSERT_EQ(got.size(), 2u) << read_bytes(out);
    std::sort(got.begin(), got.end(), [](const P3& l, const P3& r) { return l.x < r.x; });
    const double c[2] = {0.375, 2.375};
    for (int k = 0; k < 2; ++k) {
        EXPECT_NEAR(got[k].x, c[k], 1e-6);
        EXPECT_NEAR(got[k].y, c[k], 1e-6);
        EXPECT_NEAR(got[k].z, c[k], 1e-6);
    }
}

TEST_F(CliApply, RandomSampleIsASeededSubset) {
    std::vector<P3> pts;
    for (int i = 0; i < 10; ++i) pts.push_back({double(i), double(2 * i), double(-3 * i)});
    const std::string in = write_file("in.xyz", xyz_text(pts));
    const std::string o1 = path("o1.xyz"), o2 = path("o2.xyz");
    const CommandResult r1 =
        cli({"apply", "random_sample", in, o1, "--param", "points=3", "--seed", "42"});
    ASSERT_EQ(r1.status, 0) << r1.output;
    const CommandResult r2 =
        cli({"apply", "random_sample", in, o2, "--param", "points=3", "--seed", "42"});
    ASSERT_EQ(r2.status, 0) << r2.output;
    const std::vector<P3> got = read_xyz_points(o1);
    ASSERT_EQ(got.size(), 3u) << read_bytes(o1);
    std::set<int> seen;
    for (const auto& p : got) {
        const int i = static_cast<int>(std::lround(p.x));
        ASSERT_TRUE(i >= 0 && i < 10) << p.x;
        EXPECT_EQ(p.x, double(i));
        EXPECT_EQ(p.y, double(2 * i));
        EXPECT_EQ(p.z, double(-3 * i));
        seen.insert(i);
    }
    EXPECT_EQ(seen.size(), 3u);  // without replacement
    EXPECT_EQ(read_bytes(o1), read_bytes(o2));
}

TEST_F(CliApply, MalformedInputNamesTheFile) {
    const std::string in = write_file("bad.xyz", "0 0 0\n1 zero 0\n"), out = path("out.xyz");
    const CommandResult r = cli({"apply", "identity", in, out});
    EXPECT_NE(r.status, 0) << r.output;
    EXPECT_TRUE(contains(r.err, in)) << r.err;
    EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliApply, UnknownMethodOrParamIsAnError) {
    const std::string in = write_file("in.xyz", "0 0 0\n1 1 1\n"), out = path("out.xyz");
    const CommandResult u = cli({"apply", "voxel", in, out});
    EXPECT_NE(u.status, 0) << u.output;
    EXPECT_TRUE(contains(u.err, "voxel_grid_pcl")) << u.err;
    const CommandResult p = cli({"apply", "voxel_grid_pcl", in, out, "--param", "leaf_m=0"});
    EXPECT_NE(p.status, 0) << p.output;
    EXPECT_TRUE(contains(p.err, "leaf_m")) << p.err;
    EXPECT_FALSE(fs::exists(out));
}

}  // namespace
