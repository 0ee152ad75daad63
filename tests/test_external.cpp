// External methods (methods/external/): each kind runs a tiny script of ours
// (tests/data/external/, pure python3) and is checked against a C++ brute force of the same
// rule; failing scripts (non-zero exit, hang, garbage, no output, wrong rows) fail cleanly with
// a ProcessError carrying what the program printed; the runner records it (status "timeout"
// for a timeout). core/process and the command template are tested on their own first.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>

#include "core/error.hpp"
#include "core/process.hpp"
#include "core/random.hpp"
#include "core/registry.hpp"
#include "methods/external/external_common.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

using test::TempDir;
using Clock = std::chrono::steady_clock;

using test::py;

Params params_of(const std::string& method, const json& given) {
    const MethodInfo* info = Registry::get().method(method);
    EXPECT_NE(info, nullptr) << method;
    return resolve_params(info->params, given, method);
}

// 300 points in a box with every optional field; distinct coordinates.
Cloud box_cloud() {
    std::mt19937_64 rng(5);
    Cloud c;
    for (int i = 0; i < 300; ++i) {
        c.points.emplace_back(static_cast<float>(uniform01(rng)),
                              static_cast<float>(uniform01(rng)),
                              static_cast<float>(uniform01(rng)) - 0.5f);
        c.normals.emplace_back(0.f, 0.f, 1.f);
        c.colors.push_back(Rgb8{static_cast<uint8_t>(i), static_cast<uint8_t>(255 - i % 256), 9});
        c.intensity.push_back(static_cast<float>(i) * 0.25f);
    }
    return c;
}

std::string what_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const std::exception& e) {
        return e.what();
    }
    return "(no exception)";
}

bool contains(const std::string& s, const std::string& part) {
    return s.find(part) != std::string::npos;
}

// --- the command template ---------------------------------------------------------------------

TEST(ExternalTemplate, PlaceholdersBracesAndErrors) {
    const std::set<std::string> names{"input", "output", "k"};
    const external::CommandTemplate t("m", "awk '{{print}}' {input} > {output} # {k}}}", names);
    EXPECT_EQ(t.fill({{"input", "'a'"}, {"output", "'b'"}, {"k", "3"}}),
              "awk '{print}' 'a' > 'b' # 3}");
    EXPECT_EQ(t.used(), names);
    auto err = [&](const std::string& text) {
        return what_of([&] { external::CommandTemplate("m", text, names); });
    };
    EXPECT_TRUE(contains(err("x {inptu} {output}"), "column 3: unknown placeholder {inptu}"));
    EXPECT_TRUE(contains(err("x {input"), "unmatched '{'"));
    EXPECT_TRUE(contains(err("x {input}} y"), "unmatched '}'"));
    EXPECT_TRUE(contains(err("x {} y"), "bad placeholder {}"));
    EXPECT_TRUE(contains(err("x {in put} y"), "bad placeholder"));
}

TEST(ExternalTemplate, ConstructionChecksTheCommandAndTheExtras) {
    auto make = [](const std::string& method, const json& given) {
        return what_of([&] {
            const MethodInfo* m = Registry::get().method(method);
            const Params p = resolve_params(m->params, given, method);
            if (m->kind() == StageKind::detector) m->make_detector(p);
            if (m->is_cloud_stage()) m->make_cloud_stage(p);
            if (m->kind() == StageKind::descriptor) m->make_descriptor(p);
        });
    };
    EXPECT_TRUE(contains(make("external_detector", json::object()),
                         "external_detector: set params.command, e.g. python3 my_detector.py "
                         "{input} {output}"));
    EXPECT_TRUE(
        contains(make("external_filter", {{"command", "x {input}"}}), "must name {output}"));
    EXPECT_TRUE(contains(make("external_descriptor", {{"command", "x {input} {output}"}}),
                         "must name {keypoints}"));
    EXPECT_TRUE(contains(make("external_filter", {{"command", "x {input} {output}"}, {"foo", 2}}),
                         "params.foo is given but params.command has no {foo}"));
    EXPECT_TRUE(
        contains(make("external_filter", {{"command", "x {input} {output} {seed}"}, {"seed", 2}}),
                 "built-in placeholder"));
    EXPECT_TRUE(
        contains(make("external_filter", {{"command", "x {input} {output}"}, {"foo", {1, 2}}}),
                 "expected a scalar"));
    EXPECT_EQ(make("external_upsampler", {{"command", "x {input} {output} {ratio} {a}{b}{c}"},
                                          {"a", true},
                                          {"b", "s t"},
                                          {"c", 0.5}}),
              "(no exception)");
}

// --- each kind on a script of ours ------------------------------------------------------------

TEST(External, FilterReturnsWhatTheProgramWrote) {
    const Cloud in = box_cloud();
    const Params p = params_of(
        "external_filter",
        {{"command", py("every_second.py") + " {input} {output}"}, {"output_format", "ply"}});
    Context ctx{1, 1};
    const Cloud out =
        Registry::get().method("external_filter")->make_cloud_stage(p)->apply(in, ctx);
    ASSERT_EQ(out.size(), 150u);
    ASSERT_TRUE(out.has_normals() && out.has_colors() && out.has_intensity());
    for (size_t k = 0; k < out.size(); ++k) {
        EXPECT_EQ(out.points[k], in.points[2 * k]);
        EXPECT_EQ(out.normals[k], in.normals[2 * k]);
        EXPECT_EQ(out.colors[k], in.colors[2 * k]);
        EXPECT_EQ(out.intensity[k], in.intensity[2 * k]);
    }
}

TEST(External, UpsamplerFollowsTheOutputSizeProtocol) {
    Cloud sphere;  // 200 points on the unit sphere (golden spiral)
    for (int i = 0; i < 200; ++i) {
        const double z = 1.0 - (i + 0.5) / 100.0, r = std::sqrt(1 - z * z), a = i * 2.399963;
        sphere.points.emplace_back(r * std::cos(a), r * std::sin(a), z);
    }
    const double jitter = 0.002;
    for (const double ratio : {4.0, 2.5}) {
        SCOPED_TRACE(ratio);
        const Params p = params_of(
            "external_upsampler",
            {{"command", py("upsample_jitter.py") + " {input} {output} {ratio} {seed} {jitter}"},
             {"input_format", "xyz"},
             {"ratio", ratio},
             {"jitter", jitter}});
        Context ctx{9, 2};
        const Cloud out =
            Registry::get().method("external_upsampler")->make_cloud_stage(p)->apply(sphere, ctx);
        EXPECT_EQ(out.size(), static_cast<size_t>(std::llround(ratio * 200)));
        EXPECT_EQ(ctx.counts["points_made"], std::ceil(ratio) * 200);  // FPS down from 3N for 2.5
        EXPECT_EQ(ctx.counts["points_short"], 0.0);
        for (const Vec3f& q : out.points)  // on the sphere, within the jitter
            EXPECT_LE(std::fabs(q.norm() - 1.0), jitter * std::sqrt(3.0) + 1e-6);
    }
}

// The script's rule in C++: the `count` largest z, ties to the lower index.
std::vector<int64_t> top_z(const Cloud& c, size_t count) {
    std::vector<int64_t> order(c.size());
    for (size_t i = 0; i < c.size(); ++i) order[i] = static_cast<int64_t>(i);
    std::stable_sort(order.begin(), order.end(), [&](int64_t a, int64_t b) {
        return c.points[static_cast<size_t>(a)].z() > c.points[static_cast<size_t>(b)].z();
    });
    order.resize(count);
    return order;
}

Keypoints detect(const json& given, const Cloud& in) {
    Context ctx{3, 1};
    return Registry::get()
        .method("external_detector")
        ->make_detector(params_of("external_detector", given))
        ->detect(in, ctx);
}

TEST(External, DetectorIndicesAndPositionsWithOrWithoutResponses) {
    const Cloud in = box_cloud();
    const std::vector<int64_t> best = top_z(in, 25);
    // {mode} and {count} are the script's own parameters, passed through as extras.
    const std::string cmd = py("top_z.py") + " {input} {output} {mode} {count}";
    for (const std::string mode : {"indices", "indices_plain", "positions", "positions_plain"}) {
        SCOPED_TRACE(mode);
        const bool positions = mode.rfind("positions", 0) == 0, plain = contains(mode, "plain");
        const Keypoints kp = detect({{"command", cmd},
                                     {"mode", mode},
                                     {"count", 25},
                                     {"keypoints_as", positions ? "positions" : "indices"}},
                                    in);
        ASSERT_EQ(kp.size(), 25u);
        std::vector<int64_t> expect = best;
        if (!positions) std::sort(expect.begin(), expect.end());  // indices come sorted
        EXPECT_EQ(kp.source_index, expect);
        for (size_t k = 0; k < kp.size(); ++k) {
            const auto i = static_cast<size_t>(kp.source_index[k]);
            EXPECT_EQ(kp.points[k], in.points[i]);
            const size_t rank = static_cast<size_t>(
                std::find(best.begin(), best.end(), kp.source_index[k]) - best.begin());
            EXPECT_EQ(kp.response[k], plain ? static_cast<float>(25 - rank) : in.points[i].z());
        }
    }
}

TEST(External, DescriptorRowsPerKeypointWithNanRows) {
    const Cloud in = box_cloud();
    Keypoints kp;
    for (size_t i = 0; i < in.size(); i += 30) {
        kp.points.push_back(in.points[i]);
        kp.source_index.push_back(static_cast<int64_t>(i));
        kp.response.push_back(1.f);
    }
    kp.points.emplace_back(5.f, 5.f, 5.f), kp.source_index.push_back(-1), kp.response.push_back(1);
    const Params p =
        params_of("external_descriptor",
                  {{"command", py("centroid_descriptor.py") + " {input} {keypoints} {output}"}});
    Context ctx{1, 1};
    const Features f =
        Registry::get().method("external_descriptor")->make_descriptor(p)->describe(in, kp, ctx);
    ASSERT_EQ(f.dim, 4);
    ASSERT_EQ(f.size(), kp.size());
    Vec3d c = Vec3d::Zero();
    for (const auto& q : in.points) c += q.cast<double>();
    c /= static_cast<double>(in.size());
    for (size_t k = 0; k + 1 < kp.size(); ++k) {
        for (int j = 0; j < 3; ++j) EXPECT_EQ(f.row(k)[j], kp.points[k][j]);
        EXPECT_NEAR(f.row(k)[3], (kp.points[k].cast<double>() - c).norm(), 1e-6);
    }
    for (int j = 0; j < 4; ++j) EXPECT_TRUE(std::isnan(f.row(kp.size() - 1)[j]));
}

// --- failing scripts --------------------------------------------------------------------------

TEST(External, AFailingScriptIsAProcessErrorWithItsOutput) {
    const Cloud in = box_cloud();
    try {
        detect({{"command", py("misbehave.py") + " fail {input} {output}"}}, in);
        FAIL() << "no exception";
    } catch (const ProcessError& e) {
        const std::string what = e.what();
        EXPECT_TRUE(contains(what, "external_detector: command exited with status 3")) << what;
        EXPECT_TRUE(contains(what, "last stderr line: boom: cannot open weights.pth")) << what;
        EXPECT_EQ(e.exit_status(), 3);
        EXPECT_FALSE(e.timed_out());
        EXPECT_EQ(e.stdout_tail(), "starting the detector\n");
        EXPECT_EQ(e.stderr_tail(), "loading weights\nboom: cannot open weights.pth\n");
        EXPECT_TRUE(contains(e.command(), "misbehave.py fail '/"));
    }
}

TEST(External, AHangingScriptTimesOut) {
    const TempDir dir;
    const auto t0 = Clock::now();
    try {
        detect({{"command", py("misbehave.py") + " hang {input} {output} " + dir.file("pids")},
                {"timeout_s", 1.0}},
               box_cloud());
        FAIL() << "no exception";
    } catch (const ProcessError& e) {
        EXPECT_TRUE(e.timed_out());
        EXPECT_TRUE(contains(e.what(), "timed out after 1 s (timeout_s)")) << e.what();
    }
    EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 3.0);
}

TEST(External, BadOutputNamesTheFileAndLine) {
    const Cloud in = box_cloud();
    const std::string bad = py("misbehave.py");
    auto detector_error = [&](const std::string& mode, const std::string& as) {
        return what_of([&] {
            detect({{"command", bad + " " + mode + " {input} {output}"}, {"keypoints_as", as}}, in);
        });
    };
    std::string w = detector_error("garbage", "positions");
    EXPECT_TRUE(contains(w, "output.txt: line 3: expected a number, found 'two'")) << w;
    w = detector_error("garbage", "indices");
    EXPECT_TRUE(contains(w, "output.txt: line 1: expected 'index [response]'")) << w;
    w = detector_error("badindex", "indices");
    EXPECT_TRUE(contains(w, "output.txt: line 2: index 99999 out of range: {input} has 300")) << w;
    w = detector_error("none", "indices");
    EXPECT_TRUE(contains(w, "exited 0 but wrote no {output}")) << w;

    // A cloud stage reads {output} with our readers (xyz here).
    w = what_of([&] {
        Context ctx{1, 1};
        Registry::get()
            .method("external_filter")
            ->make_cloud_stage(
                params_of("external_filter", {{"command", bad + " garbage {input} {output}"}}))
            ->apply(in, ctx);
    });
    EXPECT_TRUE(contains(w, "output.xyz: line 3: expected a number, found 'two'")) << w;

    Keypoints kp;
    for (size_t i = 0; i < 5; ++i)
        kp.points.push_back(in.points[i]), kp.source_index.push_back(static_cast<int64_t>(i));
    for (const std::string mode : {"rows", "width"}) {
        w = what_of([&] {
            Context ctx{1, 1};
            Registry::get()
                .method("external_descriptor")
                ->make_descriptor(
                    params_of("external_descriptor",
                              {{"command", bad + " " + mode + " {input} {output} {keypoints}"}}))
                ->describe(in, kp, ctx);
        });
        EXPECT_TRUE(contains(w, mode == "rows" ? "output.txt: 2 rows for 5 keypoints"
                                               : "output.txt: line 2: expected 3 columns"))
            << w;
    }
}

TEST(External, TemporaryFilesAreRemoved) {
    const TempDir dir;
    const std::string probe = dir.file("where");
    // The script records the folder of {input}; it must be gone afterwards, failure or not.
    for (const std::string tail : {"", "; exit 1"}) {
        const std::string cmd = "dirname {input} > " + shell_quote(probe) + "; " +
                                py("every_second.py") + " {input} {output}" + tail;
        try {
            Context ctx{1, 1};
            Registry::get()
                .method("external_filter")
                ->make_cloud_stage(
                    params_of("external_filter", {{"command", cmd}, {"output_format", "ply"}}))
                ->apply(box_cloud(), ctx);
        } catch (const ProcessError&) {
        }
        std::ifstream in(probe);
        std::string folder;
        ASSERT_TRUE(std::getline(in, folder));
        EXPECT_TRUE(contains(folder, "pcbench_external_")) << folder;
        EXPECT_FALSE(std::filesystem::exists(folder)) << folder;
    }
}

}  // namespace
}  // namespace pcb
