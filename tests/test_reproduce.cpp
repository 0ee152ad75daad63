// A committed report is reproduced byte for byte: the quickstart report (reports/quickstart, made
// by `scripts/reproduce quickstart`) is recomputed from scratch — a fresh `pcbench run` into an
// empty folder, then `pcbench report` — and every file is compared with the committed one:
// runs.csv with its timing columns left out (timings_s.*, time_s, time_s.*; wall-clock values
// differ between runs), every table file as is (no quickstart table holds a timing).
#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>

#include "core/fs.hpp"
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
}

}  // namespace
}  // namespace pcb
