// `pcbench report` at scale (issue: 10^5 records in seconds, 10^6 in under a minute): a plan of N
// runs (a grid of 10 x N/10 identity filters on one tiny mesh sample), N synthetic ok records
// (six metrics, four counts, two timings each) written once into a temp folder, then each phase
// of the report timed on its own: planning the stored manifest, reading the records, putting them
// in plan order, runs.csv, and one 10 x N/10 table. `--benchmark_filter=.*/100000` for 10^5.
#include <benchmark/benchmark.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <string>

#include "harness/collect.hpp"
#include "harness/manifest.hpp"
#include "harness/store.hpp"
#include "harness/tables.hpp"

namespace {

namespace fs = std::filesystem;
using pcb::ojson;

ojson manifest(size_t runs) {
    ojson values = ojson::array();
    for (size_t i = 0; i < runs / 10; ++i) values.push_back(static_cast<int64_t>(i));
    ojson m = ojson::parse(R"({"name": "bench_report", "seed": 1,
      "dataset": {"generator": "mesh_sample", "params": {"mesh": "bunny00", "points": 10,
                  "gt_points": 10}, "grid": {"noise_sigma": [0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6,
                  0.7, 0.8, 0.9]}},
      "stages": {"filter": [{"method": "random_sample", "params": {"ratio": 1.0}}]},
      "metrics": ["chamfer_l1_avg", "points_out", "time_s"],
      "tables": [{"title": "CD", "rows": "filter.points", "cols": "dataset.noise_sigma",
                  "value": "chamfer_l1_avg"}]})");
    m["sweep"] = {{"filter.points", values}};
    return m;
}

// A results folder with `runs` records, made once per size.
const std::string& folder(size_t runs) {
    static std::map<size_t, std::string> made;
    auto it = made.find(runs);
    if (it != made.end()) return it->second;
    const std::string dir =
        (fs::temp_directory_path() / ("pcb_bench_report_" + std::to_string(runs))).string();
    fs::remove_all(dir);
    const pcb::Plan plan = pcb::make_plan(manifest(runs), dir + "/m.json");
    pcb::save_manifest(dir, plan);
    for (const auto& run : plan.runs) {
        pcb::RunRecord r;
        r.run_id = run.run_id;
        r.experiment = plan.name;
        r.index = run.index;
        r.axes = run.axes;
        const double x = static_cast<double>(run.index);
        for (const char* m : {"chamfer_l1_avg", "hausdorff", "deviation_mean", "deviation_std",
                              "fscore@0.01", "points_out"})
            r.metrics.set(m, 1e-3 * x + 0.5);
        for (const char* c : {"points_in", "points.filter", "points_out", "neurons.filter"})
            r.counts.set(c, 10);
        r.timings_s.set("dataset", 0.01);
        r.timings_s.set("filter", 0.02);
        pcb::write_record(dir, r);
    }
    return made[runs] = dir;
}

void BM_ReportPhases(benchmark::State& state) {
    const size_t runs = static_cast<size_t>(state.range(0));
    const std::string dir = folder(runs);
    double plan_s = 0, load_s = 0, order_s = 0, csv_s = 0, table_s = 0;
    using Clock = std::chrono::steady_clock;
    auto since = [](Clock::time_point t) {
        return std::chrono::duration<double>(Clock::now() - t).count();
    };
    for (auto _ : state) {
        auto t = Clock::now();
        const pcb::Plan plan = pcb::load_stored_plan(dir);
        plan_s += since(t), t = Clock::now();
        auto stored = pcb::load_records(dir);
        load_s += since(t), t = Clock::now();
        const auto records = pcb::plan_records(plan, std::move(stored));
        order_s += since(t), t = Clock::now();
        pcb::write_runs_csv(dir + "/runs.csv", plan, records);
        csv_s += since(t), t = Clock::now();
        const auto tables = pcb::build_tables(plan, records);
        benchmark::DoNotOptimize(tables.size());
        table_s += since(t);
    }
    const double n = static_cast<double>(state.iterations());
    state.counters["plan_s"] = plan_s / n;
    state.counters["load_s"] = load_s / n;
    state.counters["order_s"] = order_s / n;
    state.counters["csv_s"] = csv_s / n;
    state.counters["tables_s"] = table_s / n;
}
BENCHMARK(BM_ReportPhases)
    ->Arg(2000)
    ->Arg(20000)
    ->Arg(100000)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
