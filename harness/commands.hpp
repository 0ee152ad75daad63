// The pcbench subcommands, one function each; main.cpp only parses arguments.
#pragma once

#include <string>
#include <vector>

namespace pcb::cli {

int list(const std::string& what);
int plan(const std::string& manifest, bool as_json);
struct RunArgs {
    std::string manifest, out, shard;
    int jobs = 1, threads = 1;
    bool no_resume = false, quiet = false;
};
int run(const RunArgs& args);
int report(const std::string& dir, const std::string& formats);
int compare(const std::string& dir, const std::string& baseline, const std::string& write_baseline);
int apply(const std::string& method, const std::string& input, const std::string& output,
          const std::vector<std::string>& params, uint64_t seed, int threads);
int eval(const std::string& metric, const std::string& pred, const std::string& gt,
         const std::string& mesh, const std::vector<std::string>& params, uint64_t seed,
         int threads);
int export_dataset(const std::string& manifest, const std::string& dir);

}  // namespace pcb::cli
