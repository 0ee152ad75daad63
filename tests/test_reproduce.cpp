// A committed report is reproduced byte for byte: the quickstart report (reports/quickstart, made
// by `scripts/reproduce quickstart`) is recomputed from scratch — a fresh `pcbench run` into an
// empty folder, then `pcbench report` — and every file is compared with the committed one:
// runs.csv with its timing columns left out (timings_s.*, time_s, time_s.*; wall-clock values
// differ between runs), every table file as is (no quickstart table holds a timing).
#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>

#include "core/fs.hpp"
#include "harness/plan.hpp"
#include "test_util.hpp"

namespace pcb {
namespace {

namespace fs = std::filesystem;

// runs.csv without the timing columns. The file has no quoted commas in the header, but rows
// may: fields are split with quotes honoured.
std::string without_timings(const std::string& csv) {
    std::vector<std::vector<std::string>> rows;
    std::vector<std::string> row;
    std::string field;
    bool quoted = false;
    for (size_t i = 0; i < csv.size(); ++i) {
        const char c = csv[i];
        if (c == '"') quoted = !quoted;
        if (!quoted && c == ',') {
            row.push_back(field), field.clear();
        } else if (!quoted && c == '\n') {
            row.push_back(field), field.clear();
            rows.push_back(row), row.clear();
        } else {
            field += c;
        }
    }
    std::vector<bool> keep;
    for (const auto& h : rows.at(0))
        keep.push_back(
            !(h.rfind("timings_s.", 0) == 0 || h == "time_s" || h.rfind("time_s.", 0) == 0));
    std::ostringstream out;
    for (const auto& r : rows) {
        bool first = true;
        for (size_t i = 0; i < r.size(); ++i)
            if (i < keep.size() && keep[i]) out << (first ? "" : ",") << r[i], first = false;
        out << "\n";
    }
    return out.str();
}

TEST(Reproduce, QuickstartReportIsReproducedByteForByte) {
    const std::string root = PCB_SOURCE_DIR;
    const std::string committed = root + "/reports/quickstart";
    ASSERT_TRUE(fs::exists(committed + "/runs.csv")) << "run scripts/reproduce quickstart";
    test::TempDir dir;
    const std::string out = dir.file("quickstart");
    const auto run = test::run_command(
        {PCB_CLI, "run", root + "/experiments/quickstart.json", "--out", out, "--jobs", "2", "-q"});
    ASSERT_EQ(run.status, 0) << run.output;
    const auto report = test::run_command({PCB_CLI, "report", out});
    ASSERT_EQ(report.status, 0) << report.output;

    EXPECT_EQ(without_timings(read_file(out + "/runs.csv")),
              without_timings(read_file(committed + "/runs.csv")));
    const auto made = test::list_files(out + "/tables");
    EXPECT_EQ(made, test::list_files(committed + "/tables"));
    ASSERT_FALSE(made.empty());
    for (const auto& f : made)
        EXPECT_EQ(read_file(out + "/tables/" + f), read_file(committed + "/tables/" + f)) << f;
    EXPECT_EQ(read_file(out + "/claims.md"), read_file(committed + "/claims.md"));
    // Plot data: every plot but the timing ones (their y is a wall-clock value).
    EXPECT_EQ(read_file(out + "/plots/index.json"), read_file(committed + "/plots/index.json"));
    const ojson index = ojson::parse(read_file(out + "/plots/index.json"));
    size_t compared = 0;
    for (const auto& p : index["plots"]) {
        if (p["file"] == "filter_time") continue;  // y = time_s.filter
        const std::string f = "/plots/" + p["data"].get<std::string>();
        EXPECT_EQ(read_file(out + f), read_file(committed + f)) << f;
        ++compared;
    }
    EXPECT_GE(compared, 1u);
}

// Every committed report comes from its manifest alone (scripts/reproduce): no per-report
// script; the claim list of its README is the claims.md that pcbench report wrote; the HTML
// report is there, self-contained (no http(s) address: its CSP and the chromium test in
// test_html_report.cpp check what it loads), with the screenshot scripts/reproduce took of it;
// reports/index.html links each.
TEST(Reproduce, CommittedReportsComeFromTheirManifests) {
    const std::string root = PCB_SOURCE_DIR;
    const std::string index = read_file(root + "/reports/index.html");
    size_t reports = 0;
    for (const auto& e : fs::directory_iterator(root + "/experiments")) {
        if (e.path().extension() != ".json") continue;
        const std::string name = e.path().stem().string();
        const std::string dir = root + "/reports/" + name;
        if (!fs::exists(dir)) continue;
        SCOPED_TRACE(name);
        ++reports;
        for (const auto& f : fs::recursive_directory_iterator(dir)) {
            const std::string ext = f.path().extension().string();
            EXPECT_TRUE(ext != ".py" && ext != ".sh") << f.path() << ": a per-report script";
        }
        const std::string html = read_file(dir + "/index.html");
        EXPECT_LT(html.size(), 6u << 20) << "index.html over 6 MB";
        EXPECT_EQ(html.find("http://"), std::string::npos);
        EXPECT_EQ(html.find("https://"), std::string::npos);
        EXPECT_NE(html.find("<section id=\"claims\""), std::string::npos);
        const std::string png = read_file(dir + "/screenshot.png");
        ASSERT_GT(png.size(), 24u);
        EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
        // IHDR width: bytes 16..19, big-endian; scripts/screenshot takes 1280 px.
        const auto b = [&](size_t i) {
            return static_cast<unsigned>(static_cast<unsigned char>(png[i]));
        };
        EXPECT_EQ((b(16) << 24) | (b(17) << 16) | (b(18) << 8) | b(19), 1280u);
        EXPECT_GT(png.size(), 20000u) << "a blank screenshot?";
        EXPECT_NE(index.find("href=\"" + name + "/index.html\""), std::string::npos);
        const ojson m = ojson::parse(read_file(e.path().string()));
        if (!m.contains("claims")) continue;
        const std::string claims = read_file(dir + "/claims.md");
        const std::string readme = read_file(dir + "/README.md");
        EXPECT_NE(readme.find("<!-- claims:begin -->\n" + claims + "<!-- claims:end -->\n"),
                  std::string::npos)
            << "README.md's claim list is not claims.md: run scripts/reproduce " << name;
    }
    EXPECT_GE(reports, 9u);
}

}  // namespace
}  // namespace pcb
