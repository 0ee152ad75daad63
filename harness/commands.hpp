// The pcbench subcommands, one function each; main.cpp only parses arguments.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace pcb {
struct RunRecord;
}

namespace pcb::cli {

/// `what`: all, methods, filters, upsamplers, detectors, descriptors, aligners, metrics or
/// datasets; `format`: text, or md (all only: docs/catalogue.md).
int list(const std::string& what, const std::string& format = "text");
int plan(const std::string& manifest, bool as_json);
struct RunArgs {
    std::string manifest, out, shard;
    int jobs = 1, threads = 1;
    bool no_resume = false, quiet = false, keep_outputs = false, in_process = false;
};
int run(const RunArgs& args);
/// `pcbench rescore DIR [--manifest M]`: the metrics that DIR's stored ok runs lack (of M, saved
/// as DIR's manifest, else of DIR/manifest.json) computed and merged; nothing new is run.
/// `args.out` is DIR, `args.manifest` M or empty.
int rescore(const RunArgs& args);
/// `pcbench report DIR`; with `records` set, the records it read (one per planned run, in plan
/// order, "missing" stubs included) are moved there, so a caller does not read the store twice.
int report(const std::string& dir, const std::string& formats,
           std::vector<RunRecord>* records = nullptr);
int compare(const std::string& dir, const std::string& baseline, const std::string& write_baseline);
/// `non_finite`: the read policy of INPUT, "reject" or "drop".
int apply(const std::string& method, const std::string& input, const std::string& output,
          const std::vector<std::string>& params, uint64_t seed, int threads,
          const std::string& non_finite = "reject");
struct EvalArgs {
    std::string metric, pred, gt, mesh, t_est, t_gt, cloud, kp_a, kp_b, t_ab, cloud_b;
    std::vector<std::string> params;
    uint64_t seed = 0;
    int threads = 1;
    std::string non_finite = "reject";  // read policy of every cloud file
};
int eval(const EvalArgs& args);
/// `non_finite` (when not empty) sets the `non_finite` parameter of every dataset entry whose
/// generator declares one and that does not give it.
int export_dataset(const std::string& manifest, const std::string& dir,
                   const std::string& non_finite = "");

}  // namespace pcb::cli
