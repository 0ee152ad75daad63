// plan, run, report, compare.
#include <atomic>
#include <csignal>
#include <filesystem>
#include <iostream>
#include <optional>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "harness/collect.hpp"
#include "harness/commands.hpp"
#include "harness/compare.hpp"
#include "harness/html_report.hpp"
#include "harness/plots.hpp"
#include "harness/report_claims.hpp"
#include "harness/runner.hpp"
#include "harness/store.hpp"
#include "harness/tables.hpp"

namespace pcb::cli {

namespace fs = std::filesystem;

int plan(const std::string& manifest, bool as_json) {
    const Plan p = load_plan(manifest);
    if (!as_json)
        std::cout << "# " << p.name << ": " << p.runs.size() << " runs (seed " << p.seed << ")\n";
    for (const auto& r : p.runs) {
        if (as_json) {
            std::cout << ojson{{"index", r.index},
                               {"run_id", r.run_id},
                               {"seed", r.seed},
                               {"axes", r.axes}}
                             .dump()
                      << "\n";
            continue;
        }
        std::cout << r.run_id << "  " << r.dataset.label << " [" << r.dataset.item << "]";
        for (const auto& s : r.stages) std::cout << " | " << s.stage << ": " << s.label;
        std::cout << "\n";
    }
    return 0;
}

namespace {

void parse_shard(const std::string& text, RunOptions& opt) {
    if (text.empty()) return;
    const auto slash = text.find('/');
    try {
        if (slash == std::string::npos) throw std::invalid_argument(text);
        opt.shard_index = std::stoi(text.substr(0, slash));
        opt.shard_count = std::stoi(text.substr(slash + 1));
    } catch (const std::exception&) {
        throw Error("--shard " + text + ": expected I/N, e.g. 0/4");
    }
}

void collect(const std::string& dir, const Plan& p) {
    write_runs_csv((fs::path(dir) / "runs.csv").string(), p, plan_records(p, load_records(dir)));
}

// SIGINT / SIGTERM during a sweep: the first asks the runner to start no further run (the runs in
// flight finish and are stored); the handler then resets, so a second signal ends the process.
std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};
void on_stop_signal(int sig) {
    g_signal.store(sig);
    g_stop.store(true);
}

void install_stop_handlers() {
    struct sigaction sa {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESETHAND;
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
}

}  // namespace

namespace {

// Runs (or rescores) `p` into a.out and prints what happened; the exit status of `run`.
int sweep(const Plan& p, const RunArgs& a, bool rescore_only) {
    RunOptions opt;
    opt.out_dir = a.out.empty() ? "results/" + p.name : a.out;
    opt.jobs = a.jobs;
    opt.threads = a.threads;
    opt.resume = !a.no_resume;
    opt.progress = !a.quiet;
    opt.keep_outputs = a.keep_outputs;
    opt.rescore_only = rescore_only;
    opt.isolate = !a.in_process;
    parse_shard(a.shard, opt);
    install_stop_handlers();
    opt.stop = &g_stop;
    const RunSummary s = run_plan(p, opt);
    std::string collect_error;  // e.g. disk full: the records stay, the summary can be redone
    // A shard shares the folder with others still running: runs.csv is the collect step's
    // (`pcbench collect`, or the collect job of `pcbench submit`), written once they are all done.
    const bool sharded = opt.shard_count > 1;
    if (!sharded) try {
            collect(opt.out_dir, p);
        } catch (const std::exception& e) {
            collect_error = e.what();
        }
    std::cerr << "pcbench: " << s.planned << " runs planned, " << s.in_shard << " in this shard, "
              << s.skipped << " already ok, " << s.elsewhere << " run by another process, ";
    if (s.rescored > 0 || rescore_only)
        std::cerr << s.rescored << " rescored (the metrics they lacked computed), ";
    if (rescore_only) std::cerr << s.unrun << " not stored as ok (`pcbench run` runs them), ";
    std::cerr << s.ok << " ok, " << s.failed << " failed; records in " << runs_dir(opt.out_dir);
    if (sharded)
        std::cerr << "; once every shard is done, `pcbench collect " << opt.out_dir
                  << "` writes runs.csv, the tables and the verdict\n";
    else
        std::cerr << ", summary in " << (fs::path(opt.out_dir) / "runs.csv").string() << "\n";
    if (!s.problems.empty()) {
        std::cerr << "pcbench: runs not ok:";
        for (const auto& [status, n] : s.by_status) std::cerr << " " << n << " " << status;
        std::cerr << " (rerun on resume; each record's error says why)\n";
        for (const auto& p : s.problems) {
            std::string first = p.error.substr(0, p.error.find('\n'));
            if (first.size() > 200) first = first.substr(0, 200) + "...";
            std::cerr << "  " << p.run_id << " " << p.status << "  " << p.label << ": " << first
                      << "\n";
        }
        if (s.failed > s.problems.size())
            std::cerr << "  ... and " << s.failed - s.problems.size() << " more (runs.csv)\n";
    }
    if (s.unstored > 0)
        std::cerr << "pcbench: " << s.unstored
                  << " runs were computed but not stored (first: " << s.store_error
                  << "); make room in " << opt.out_dir
                  << " and run the same command again: the stored runs are kept\n";
    if (!collect_error.empty())
        std::cerr << "pcbench: cannot write the summary runs.csv (" << collect_error
                  << "); `pcbench report " << opt.out_dir << "` writes it again\n";
    if (s.not_started > 0 || g_stop.load()) {
        const int sig = g_signal.load();
        std::cerr << "pcbench: stopped by " << (sig == SIGINT ? "SIGINT" : "SIGTERM") << ": "
                  << s.not_started << " runs not started (the runs in flight finished and are "
                  << "stored";
        if (s.interrupted > 0)
            std::cerr << ", but " << s.interrupted
                      << " that the signal stopped too, left unrecorded";
        std::cerr << "); run the same command again to complete the sweep\n";
        return 128 + (sig == 0 ? SIGTERM : sig);
    }
    return s.failed > 0 || !collect_error.empty() ? 1 : 0;
}

}  // namespace

int run(const RunArgs& a) { return sweep(load_plan(a.manifest), a, false); }

int rescore(const RunArgs& a) {
    if (!fs::exists(fs::path(a.out) / "manifest.json"))
        throw Error(a.out + ": no manifest.json here; is this a folder written by `pcbench run`?");
    return sweep(a.manifest.empty() ? load_stored_plan(a.out) : load_plan(a.manifest), a, true);
}

int report(const std::string& dir, const std::string& formats,
           std::vector<RunRecord>* records_out) {
    std::vector<std::string> list;
    for (size_t start = 0; start <= formats.size();) {
        const size_t comma = std::min(formats.find(',', start), formats.size());
        if (comma > start) list.push_back(formats.substr(start, comma - start));
        start = comma + 1;
    }
    bool html = false;
    std::vector<std::string> table_formats;
    for (const auto& f : list) {
        if (f == "html")
            html = true;
        else if (f == "md" || f == "csv" || f == "tex")
            table_formats.push_back(f);
        else
            throw Error("--format " + f + ": expected md, csv, tex or html");
    }
    const Plan p = load_stored_plan(dir);
    auto records = plan_records(p, load_records(dir, true));
    write_runs_csv((fs::path(dir) / "runs.csv").string(), p, records);
    size_t missing = 0;
    for (const auto& r : records) missing += !r.ok();
    const auto tables = build_tables(p, records);
    std::cout << write_tables(dir, tables, table_formats);
    if (p.tables.empty())
        std::cout << "(the manifest declares no tables; runs.csv has every run)\n";
    const auto claims = evaluate_claims(p, tables);
    const std::string claims_md = render_claims_markdown(claims);
    if (!p.claims.empty()) {
        atomic_write_string((fs::path(dir) / "claims.md").string(), claims_md);
        std::cout << "### Claims\n\n" << claims_md << "\n";
    }
    const auto plots = build_plots(p, records);
    write_plot_data(dir,
                    plots);  // index.json even when empty: scripts/plot.py then has nothing to do
    for (const auto& d : plots)
        for (const auto& why : d.skipped)
            std::cerr << "pcbench: plot point skipped: " << why << "\n";
    std::cerr << "pcbench: " << records.size() - missing << "/" << records.size()
              << " runs ok; wrote " << (fs::path(dir) / "runs.csv").string() << ", "
              << tables.size() << " table(s) under " << (fs::path(dir) / "tables").string();
    if (!p.claims.empty()) std::cerr << ", " << claims.size() << " claim(s) in claims.md";
    if (!plots.empty())
        std::cerr << ", " << plots.size() << " plot(s) of data under "
                  << (fs::path(dir) / "plots").string() << " (scripts/plot.py draws them)";
    if (html) {
        write_html_report(dir, p, records, tables, claims, plots);
        std::cerr << ", " << (fs::path(dir) / "report" / "index.html").string();
    }
    std::cerr << "\n";
    if (records_out) *records_out = std::move(records);
    return 0;
}

int compare(const std::string& dir, const std::string& baseline,
            const std::string& write_baseline) {
    const Plan p = load_stored_plan(dir);
    const auto records = plan_records(p, load_records(dir));
    if (!write_baseline.empty()) {
        // Rewriting a baseline keeps its policy (hand-set tolerances, ignores, note).
        std::optional<ojson> kept;
        if (fs::exists(write_baseline)) {
            try {
                const ojson old = ojson::parse(read_file(write_baseline));
                if (old.contains("policy") && old["policy"].is_object()) kept = old["policy"];
            } catch (const ojson::parse_error& e) {
                throw Error(write_baseline + ": invalid JSON (" + e.what() +
                            "); delete it to write a baseline with the default policy");
            }
        }
        const ojson b = make_baseline(p, records, kept ? &*kept : nullptr);
        atomic_write_string(write_baseline, b.dump(2) + "\n");
        std::cout << "wrote baseline " << write_baseline << " with " << b["runs"].size()
                  << " runs\n";
        return 0;
    }
    const CompareResult res = compare_to_baseline_file(records, baseline);
    std::cout << res.markdown;
    return res.regressions > 0 ? 1 : 0;
}

}  // namespace pcb::cli
