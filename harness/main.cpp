// pcbench: regenerate point-cloud research tables from a JSON manifest.
// Exit status: 0 success; 1 a run failed, a regression, or an error; 2 an invalid manifest;
// 130 / 143 a sweep stopped by SIGINT / SIGTERM (the runs in flight were stored).
#include <CLI/CLI.hpp>
#include <iostream>

#include "core/error.hpp"
#include "harness/commands.hpp"
#include "harness/html_report.hpp"
#include "harness/submit.hpp"
#include "harness/worker.hpp"

int main(int argc, char** argv) {
    if (pcb::is_worker_invocation(argc, argv)) return pcb::worker_main(argc, argv);
    CLI::App app{
        "pcbench: regenerate point-cloud research tables from a JSON manifest.\n"
        "Exit status: 0 ok; 1 failed runs, regressions or errors; 2 invalid manifest; 130/143 a "
        "sweep stopped by SIGINT/SIGTERM (rerun to complete it)."};
    app.require_subcommand(1);
    app.set_help_all_flag("--help-all", "help for every subcommand");

    std::string what = "all", list_format = "text";
    auto* list = app.add_subcommand(
        "list", "catalogue of methods, metrics and datasets with parameter docs");
    list->add_option("what", what,
                     "all | methods | filters | upsamplers | detectors | descriptors | aligners | "
                     "metrics | datasets")
        ->capture_default_str()
        ->check(CLI::IsMember({"all", "methods", "filters", "upsamplers", "detectors",
                               "descriptors", "aligners", "metrics", "datasets"}));
    list->add_option("--format", list_format,
                     "text, or md: the whole registry as Markdown (docs/catalogue.md)")
        ->capture_default_str()
        ->check(CLI::IsMember({"text", "md"}));

    std::string manifest;
    bool as_json = false;
    auto* plan = app.add_subcommand("plan", "list the runs a manifest expands to, with their ids");
    plan->add_option("MANIFEST", manifest, "experiment manifest (JSON)")->required();
    plan->add_flag("--json", as_json, "print the plan as JSON lines");

    pcb::cli::RunArgs run_args;
    auto* run = app.add_subcommand("run", "run every run of a manifest (resumes by default)");
    run->add_option("MANIFEST", run_args.manifest, "experiment manifest (JSON)")->required();
    run->add_option("--out", run_args.out, "results folder (default results/<name>)");
    run->add_option("--jobs,-j", run_args.jobs, "runs in parallel")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    run->add_option("--threads", run_args.threads, "threads per run for stages and metrics")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    run->add_option("--shard", run_args.shard,
                    "I/N: run only shard I (0-based) of N, split by run id; N processes (other "
                    "machines too) may share one --out; a shard leaves runs.csv to `pcbench "
                    "collect`");
    run->add_flag("--no-resume", run_args.no_resume, "run again even the runs stored as ok");
    run->add_flag("--quiet,-q", run_args.quiet, "no progress output");
    run->add_flag("--in-process", run_args.in_process,
                  "run the runs as threads of this process instead of worker processes (the "
                  "same records; a crash then ends the sweep; for debuggers)");
    run->add_flag("--keep-outputs", run_args.keep_outputs,
                  "keep what each run's metrics read (final clouds, keypoints, pose) under "
                  "DIR/outputs, content-addressed, so a metric added later is computed from them "
                  "without running the stages again");

    pcb::cli::RunArgs rescore_args;
    auto* rescore = app.add_subcommand(
        "rescore",
        "compute the metrics that stored runs lack (a metric added to the manifest) and nothing "
        "else: from kept outputs (run --keep-outputs), else by running their stages again");
    rescore->add_option("DIR", rescore_args.out, "results folder of `pcbench run`")->required();
    rescore->add_option("--manifest", rescore_args.manifest,
                        "manifest with the new metrics (saved as DIR's manifest; same experiment "
                        "name); default DIR/manifest.json");
    rescore->add_option("--jobs,-j", rescore_args.jobs, "runs in parallel")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    rescore->add_option("--threads", rescore_args.threads, "threads per run")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    rescore->add_flag("--keep-outputs", rescore_args.keep_outputs,
                      "keep the outputs of the runs whose stages are run again");
    rescore->add_flag("--quiet,-q", rescore_args.quiet, "no progress output");
    rescore->add_flag("--in-process", rescore_args.in_process,
                      "threads of this process instead of worker processes");

    pcb::SubmitOptions sub;
    auto* submit = app.add_subcommand(
        "submit",
        "run a manifest on a Slurm cluster: a job array of `run --shard I/N` tasks into one "
        "results folder, then a collect job (afterany) that writes runs.csv, the report and "
        "DIR/verdict.json; submitting again runs only the shards with runs not stored ok");
    submit->add_option("MANIFEST", sub.manifest, "experiment manifest (JSON)")->required();
    submit->add_option("--out", sub.out,
                       "results folder on a filesystem every node sees (default results/<name>); "
                       "the scripts and logs go to DIR/slurm/");
    submit
        ->add_option("--tasks,-n", sub.tasks,
                     "N: array tasks = shards (default min(8, runs)); fixed at the first "
                     "submission into DIR and kept in DIR/slurm/submit.json")
        ->check(CLI::PositiveNumber);
    submit
        ->add_option("--cpus-per-task,-c", sub.cpus_per_task,
                     "CPUs of each task (sbatch --cpus-per-task); a task runs cpus/threads runs at "
                     "a time (--jobs)")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    submit
        ->add_option("--threads", sub.threads,
                     "threads of each run (run --threads); at most --cpus-per-task")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    submit->add_option("--partition,-p", sub.partition,
                       "sbatch --partition (default: the cluster's)");
    submit->add_option("--time,-t", sub.time,
                       "sbatch --time of each task and of the collect job, e.g. 2:00:00");
    submit->add_option("--mem", sub.mem, "sbatch --mem of each task, e.g. 4G");
    submit->add_option("--account,-A", sub.account, "sbatch --account");
    submit
        ->add_option("--sbatch-arg", sub.sbatch_args,
                     "another sbatch argument for both jobs, e.g. --sbatch-arg=--qos=long "
                     "(repeatable)")
        ->expected(1)
        ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
    submit->add_option("--baseline", sub.baseline,
                       "the collect job also compares against this baseline (compare.md; a "
                       "regression makes the verdict 'regressions')");
    submit->add_option("--pcbench", sub.binary,
                       "the pcbench binary the tasks run (default this one); the nodes must see "
                       "it at this path");
    submit->add_flag("--dry-run", sub.dry_run,
                     "print the scripts and sbatch calls; submit nothing");
    submit->add_flag("--wait", sub.wait,
                     "block until the collect job ends; exit with its verdict (0 ok, 1 otherwise)");

    std::string collect_dir, collect_baseline, collect_job;
    auto* collect = app.add_subcommand(
        "collect",
        "after the shards of a sweep (submit, --shard): runs.csv, tables, claims and plot data "
        "as `report`, with --baseline compare.md, and DIR/verdict.json; exit 0 when every run is "
        "ok and nothing regressed");
    collect->add_option("DIR", collect_dir, "results folder")->required();
    collect->add_option("--baseline", collect_baseline, "baseline JSON to compare against");
    collect->add_option("--job", collect_job,
                        "the Slurm job id the verdict records (submit's collect job passes its "
                        "own; --wait checks it)");

    std::string dir, formats = "md,csv,tex";
    auto* report = app.add_subcommand(
        "report",
        "write runs.csv, the manifest's tables, claims (claims.md) and plot data (plots/); "
        "--format html adds DIR/report/index.html");
    report->add_option("DIR", dir, "results folder of `pcbench run`")->required();
    report
        ->add_option("--format", formats,
                     "comma-separated: md, csv, tex (table files), html (the HTML report)")
        ->capture_default_str();

    std::string reports_dir;
    auto* report_index = app.add_subcommand(
        "report-index", "write REPORTS/index.html: a link to each REPORTS/NAME/index.html");
    report_index->add_option("REPORTS", reports_dir, "folder of reports (e.g. reports)")
        ->required();

    std::string baseline, write_baseline;
    auto* compare =
        app.add_subcommand("compare", "check metrics against a baseline (exit 1 on regression)");
    compare->add_option("DIR", dir, "results folder of `pcbench run`")->required();
    auto* base_opt = compare->add_option("--baseline", baseline, "baseline JSON to check against");
    auto* write_opt =
        compare->add_option("--write-baseline", write_baseline, "write a baseline from DIR");
    base_opt->excludes(write_opt);

    std::string method, input, output;
    std::vector<std::string> params;
    uint64_t seed = 0;
    int threads = 1;
    auto* apply = app.add_subcommand("apply", "run one method on a cloud file");
    apply->add_option("METHOD", method, "method name (see `pcbench list methods`)")->required();
    apply->add_option("INPUT", input, "input cloud (.ply .pcd .xyz .txt .bin)")
        ->required()
        ->check(CLI::ExistingFile);
    apply->add_option("OUTPUT", output, "output cloud (format from the extension)")->required();
    apply->add_option("--param,-p", params, "method parameter key=value (repeatable)");
    apply->add_option("--seed", seed, "seed of Context::seed");
    apply->add_option("--threads", threads, "threads for the method")->check(CLI::PositiveNumber);
    std::string non_finite = "reject";
    const char* non_finite_doc =
        "points with a NaN/Inf coordinate in the input files: reject (an error naming the file "
        "and position) or drop (skipped: e.g. the invalid pixels of an organised Kinect PCD)";
    apply->add_option("--non-finite", non_finite, non_finite_doc)
        ->capture_default_str()
        ->check(CLI::IsMember({"reject", "drop"}));

    pcb::cli::EvalArgs ev;
    auto* eval = app.add_subcommand(
        "eval", "compute one metric on files and print its values as one JSON object");
    eval->add_option("METRIC", ev.metric, "metric name (see `pcbench list metrics`)")->required();
    auto file = [&](const char* flag, std::string& target, const char* doc) {
        eval->add_option(flag, target, doc)->check(CLI::ExistingFile);
    };
    file("--pred", ev.pred, "predicted / method output cloud (surface metrics)");
    file("--gt", ev.gt, "ground-truth cloud");
    file("--mesh", ev.mesh, "ground-truth mesh (.off .obj .ply)");
    file("--t-est", ev.t_est, "estimated T_target_source, 4x4 text matrix (transform metrics)");
    file("--t-gt", ev.t_gt, "true T_target_source, 4x4 text matrix");
    file("--cloud", ev.cloud, "source cloud (rms_deviation_m's centroid and radius)");
    file("--kp-a", ev.kp_a, "keypoints of view A, a cloud file (repeatability)");
    file("--kp-b", ev.kp_b, "keypoints of view B, a cloud file");
    file("--t-ab", ev.t_ab, "T_AB mapping B into A's frame, 4x4 text matrix");
    file("--cloud-b", ev.cloud_b, "cloud of view B (repeatability_visible)");
    eval->add_option("--param,-p", ev.params, "metric parameter key=value (repeatable)");
    eval->add_option("--seed", ev.seed, "seed for randomised metrics");
    eval->add_option("--threads", ev.threads, "threads")->check(CLI::PositiveNumber);
    eval->add_option("--non-finite", ev.non_finite, non_finite_doc)
        ->capture_default_str()
        ->check(CLI::IsMember({"reject", "drop"}));

    auto* dataset = app.add_subcommand("dataset", "export a manifest's dataset items as PLY files");
    dataset->add_option("MANIFEST", manifest, "experiment manifest (JSON)")->required();
    dataset
        ->add_option("--export", dir,
                     "folder to write, per dataset: <item>.ply (+ .gt.ply, .mesh.ply, .b.ply), "
                     "poses.txt, pairs.txt, dataset.json")
        ->required();
    std::string dataset_non_finite;
    dataset
        ->add_option("--non-finite", dataset_non_finite,
                     "set the `non_finite` parameter (reject | drop) of every dataset entry whose "
                     "loader reads clouds and that does not set it itself")
        ->check(CLI::IsMember({"reject", "drop"}));

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e) == 0 ? 0 : 1;  // --help: 0; a usage error (message printed): 1
    }
    try {
        if (*list) return pcb::cli::list(what, list_format);
        if (*plan) return pcb::cli::plan(manifest, as_json);
        if (*run) return pcb::cli::run(run_args);
        if (*rescore) return pcb::cli::rescore(rescore_args);
        if (*submit) return pcb::submit(sub);
        if (*collect) return pcb::collect_sweep(collect_dir, collect_baseline, collect_job);
        if (*report) return pcb::cli::report(dir, formats);
        if (*report_index) {
            pcb::write_reports_index(reports_dir);
            std::cout << "wrote " << reports_dir << "/index.html\n";
            return 0;
        }
        if (*compare) {
            if (baseline.empty() && write_baseline.empty())
                throw pcb::Error(
                    "compare: give --baseline FILE (check) or --write-baseline FILE (make one)");
            return pcb::cli::compare(dir, baseline, write_baseline);
        }
        if (*apply)
            return pcb::cli::apply(method, input, output, params, seed, threads, non_finite);
        if (*eval) return pcb::cli::eval(ev);
        if (*dataset) return pcb::cli::export_dataset(manifest, dir, dataset_non_finite);
    } catch (const pcb::ManifestError& e) {
        std::cerr << "pcbench: invalid manifest: " << e.what() << "\n";
        return 2;
    } catch (const std::exception& e) {
        std::cerr << "pcbench: error: " << e.what() << "\n";
        return 1;
    }
    return 0;
}
