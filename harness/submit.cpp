#include "harness/submit.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <set>
#include <sstream>
#include <thread>

#include "core/error.hpp"
#include "core/fs.hpp"
#include "core/process.hpp"
#include "harness/collect.hpp"
#include "harness/commands.hpp"
#include "harness/compare.hpp"
#include "harness/identity.hpp"
#include "harness/provenance.hpp"
#include "harness/store.hpp"
#include "harness/worker.hpp"

namespace pcb {

namespace fs = std::filesystem;

std::string submit_state_path(const std::string& out_dir) {
    return (fs::path(out_dir) / "slurm" / "submit.json").string();
}

bool read_submit_state(const std::string& out_dir, SubmitState& state) {
    const std::string path = submit_state_path(out_dir);
    if (!fs::exists(path)) return false;
    ojson j;
    try {
        j = ojson::parse(read_file(path));
    } catch (const ojson::parse_error& e) {
        throw Error(path + ": invalid JSON (" + e.what() +
                    "); it keeps the sweep's shard count: restore it, or submit into a new folder");
    }
    if (!j.is_object() || !j.contains("tasks") || !j["tasks"].is_number_integer() ||
        j["tasks"].get<int>() < 1 || !j.contains("manifest") || !j["manifest"].is_string())
        throw Error(path +
                    ": not a pcbench submit state (needs an integer \"tasks\" >= 1 and a "
                    "\"manifest\" path)");
    state.tasks = j["tasks"].get<int>();
    state.manifest = j["manifest"].get<std::string>();
    state.baseline = j.value("baseline", std::string());
    state.submissions.clear();
    if (j.contains("submissions") && j["submissions"].is_array())
        for (const auto& s : j["submissions"]) state.submissions.push_back(s);
    return true;
}

void write_submit_state(const std::string& out_dir, const SubmitState& state) {
    ojson j = {{"tasks", state.tasks}, {"manifest", state.manifest}, {"baseline", state.baseline}};
    j["submissions"] = ojson::array();
    for (const auto& s : state.submissions) j["submissions"].push_back(s);
    atomic_write_string(submit_state_path(out_dir), j.dump(2) + "\n");
}

std::vector<int> shards_to_run(const Plan& plan, const std::map<std::string, RunRecord>& stored,
                               int shard_count) {
    std::set<int> shards;
    for (const auto& r : plan.runs) {
        const auto it = stored.find(r.run_id);
        if (it == stored.end() || !it->second.ok()) shards.insert(shard_of(r.run_id, shard_count));
    }
    return {shards.begin(), shards.end()};
}

std::string array_spec(const std::vector<int>& shards) {
    std::string out;
    for (size_t i = 0; i < shards.size();) {
        size_t j = i;
        while (j + 1 < shards.size() && shards[j + 1] == shards[j] + 1) ++j;
        if (!out.empty()) out += ",";
        if (j - i >= 2)
            out += std::to_string(shards[i]) + "-" + std::to_string(shards[j]);
        else
            for (size_t k = i; k <= j; ++k) out += (k > i ? "," : "") + std::to_string(shards[k]);
        i = j + 1;
    }
    return out;
}

namespace {

std::string job_name(const std::string& experiment) {
    std::string n = "pcbench-" + experiment;
    for (char& c : n)
        if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.'))
            c = '_';
    return n;
}

// #SBATCH lines both scripts share (what the user chose; Slurm's defaults otherwise).
std::string common_directives(const SubmitOptions& opt) {
    std::string s;
    if (!opt.partition.empty()) s += "#SBATCH --partition=" + opt.partition + "\n";
    if (!opt.account.empty()) s += "#SBATCH --account=" + opt.account + "\n";
    if (!opt.time.empty()) s += "#SBATCH --time=" + opt.time + "\n";
    if (!opt.mem.empty()) s += "#SBATCH --mem=" + opt.mem + "\n";
    return s;
}

std::string logs_dir(const SubmitOptions& opt) {
    return (fs::path(opt.out) / "slurm" / "logs").string();
}

// sbatch's --output for a log under DIR/slurm/logs: `%` of the folder doubled (sbatch reads
// %-patterns in the whole name); passed on the command line, quoted, as #SBATCH lines are split
// at blanks and cut at '#'.
std::string output_arg(const SubmitOptions& opt, const std::string& pattern) {
    std::string dir;
    for (char c : logs_dir(opt)) dir += c == '%' ? std::string("%%") : std::string(1, c);
    return "--output=" + dir + "/" + pattern;
}

int jobs_of(const SubmitOptions& opt) { return std::max(1, opt.cpus_per_task / opt.threads); }

}  // namespace

std::string shard_script(const SubmitOptions& opt, const std::string& experiment,
                         const std::string& spec, int shard_count) {
    std::ostringstream s;
    s << "#!/bin/bash\n"
      << "#SBATCH --job-name=" << job_name(experiment) << "\n"
      << "#SBATCH --array=" << spec << "\n"
      << "#SBATCH --cpus-per-task=" << opt.cpus_per_task << "\n"
      << common_directives(opt) << "# Log of task I: " << logs_dir(opt)
      << "/shard-I-job-<array job>.log (sbatch --output).\n"
      << "# Written by `pcbench submit`: one task per shard (N = " << shard_count << ") of "
      << experiment << ".\n"
      << "# Records go to the results folder; runs.csv and the tables are the collect job's.\n"
      << "# --jobs " << jobs_of(opt) << " x --threads " << opt.threads << " = the "
      << opt.cpus_per_task << " CPU(s) of a task.\n"
      << "set -u\n"
      << "exec " << shell_quote(opt.binary) << " run " << shell_quote(opt.manifest) << " --out "
      << shell_quote(opt.out) << " --shard \"$SLURM_ARRAY_TASK_ID/" << shard_count << "\" --jobs "
      << jobs_of(opt) << " --threads " << opt.threads << "\n";
    return s.str();
}

std::string collect_script(const SubmitOptions& opt, const std::string& experiment) {
    std::ostringstream s;
    s << "#!/bin/bash\n"
      << "#SBATCH --job-name=" << job_name(experiment) << "-collect\n"
      << "#SBATCH --cpus-per-task=1\n"
      << common_directives(opt) << "# Log: " << logs_dir(opt)
      << "/collect-job-<job>.log (sbatch --output).\n"
      << "# Written by `pcbench submit`: after the shard tasks however they end (afterany),\n"
      << "# runs.csv, the tables, claims" << (opt.baseline.empty() ? "" : ", compare.md")
      << " and verdict.json of the results folder.\n"
      << "set -u\n"
      << "exec " << shell_quote(opt.binary) << " collect " << shell_quote(opt.out)
      << " --job \"$SLURM_JOB_ID\"";
    if (!opt.baseline.empty()) s << " --baseline " << shell_quote(opt.baseline);
    s << "\n";
    return s.str();
}

namespace {

// The first executable `name` on PATH, else "".
std::string on_path(const std::string& name) {
    const char* path = std::getenv("PATH");
    std::string p = path ? path : "";
    for (size_t start = 0; start <= p.size();) {
        const size_t colon = std::min(p.find(':', start), p.size());
        const std::string dir = p.substr(start, colon - start);
        const std::string file = (dir.empty() ? std::string(".") : dir) + "/" + name;
        if (::access(file.c_str(), X_OK) == 0 && !fs::is_directory(file)) return file;
        start = colon + 1;
    }
    return "";
}

std::string require_tool(const std::string& name) {
    const std::string exe = on_path(name);
    if (exe.empty())
        throw Error(name +
                    " not found on PATH: `pcbench submit` needs Slurm's client tools (Debian: "
                    "slurm-client) on a machine that can submit to the cluster; without Slurm, "
                    "run the shards yourself with `pcbench run MANIFEST --out DIR --shard I/N` "
                    "and then `pcbench collect DIR` (README: several machines without Slurm)");
    return exe;
}

std::string join(const std::vector<std::string>& v, const std::string& sep) {
    std::string out;
    for (const auto& s : v) out += (out.empty() ? "" : sep) + s;
    return out;
}

// Runs a Slurm client command; its stdout, or an Error with its stderr.
std::string slurm_call(const std::string& what, const std::string& command) {
    ScopedTempDir tmp("pcbench_slurm_");
    const ProcessResult r = run_shell(command, 120.0, tmp.file("out"), tmp.file("err"));
    if (!r.ok()) {
        std::string err = r.stderr_text;
        while (!err.empty() && (err.back() == '\n' || err.back() == '\r')) err.pop_back();
        throw Error(what + " failed: `" + command + "` " + describe(r) +
                    (err.empty() ? std::string() : ": " + err));
    }
    return r.stdout_text;
}

// sbatch --parsable prints "<id>" or "<id>;<cluster>".
std::string parse_job_id(const std::string& out, const std::string& command) {
    std::string id = out.substr(0, out.find_first_of(";\n"));
    id.erase(0, id.find_first_not_of(" \t"));
    if (id.empty() || id.find_first_not_of("0123456789") != std::string::npos)
        throw Error("sbatch printed no job id: `" + command + "` printed '" + out +
                    "'; a job may have been submitted all the same: check with squeue before "
                    "submitting again");
    return id;
}

std::string sbatch(const SubmitOptions& opt, const std::string& sbatch_exe,
                   const std::vector<std::string>& extra, const std::string& script) {
    std::string cmd = shell_quote(sbatch_exe) + " --parsable";
    for (const auto& a : opt.sbatch_args) cmd += " " + shell_quote(a);
    for (const auto& a : extra) cmd += " " + shell_quote(a);
    cmd += " " + shell_quote(script);
    return parse_job_id(slurm_call("sbatch", cmd), cmd);
}

// Which of `ids` squeue still lists (pending, running, completing...), with each one's state and
// reason ("123 PENDING Priority"), one entry per listed task. The user's SQUEUE_* settings (which
// states, users, format) are cleared for the call and only the asked ids are kept; a failing
// squeue is asked again twice (a busy controller times out) before it is an error.
std::vector<std::string> queued(const std::string& squeue_exe,
                                const std::vector<std::string>& ids) {
    if (ids.empty()) return {};
    const std::string list = join(ids, ",");
    const std::string cmd =
        "for v in $(env | sed -n 's/^\\(SQUEUE_[A-Za-z0-9_]*\\)=.*/\\1/p'); do unset \"$v\"; "
        "done; " +
        shell_quote(squeue_exe) + " -h -o '%F %T %r' -j " + list;
    ScopedTempDir tmp("pcbench_slurm_");
    ProcessResult r;
    for (int attempt = 0; attempt < 3; ++attempt) {
        if (attempt > 0) std::this_thread::sleep_for(std::chrono::seconds(3));
        r = run_shell(cmd, 120.0, tmp.file("out"), tmp.file("err"));
        // squeue exits 1 with "Invalid job id specified" once every id has left the
        // controller's memory (MinJobAge): none is queued then.
        if (r.ok() || r.stderr_text.find("Invalid job id") != std::string::npos) break;
    }
    if (!r.ok()) {
        if (r.stderr_text.find("Invalid job id") != std::string::npos) return {};
        throw Error("squeue failed: `" + cmd + "` " + describe(r) + ": " +
                    last_line(r.stderr_text));
    }
    const std::set<std::string> asked(ids.begin(), ids.end());
    std::vector<std::string> left;
    std::istringstream in(r.stdout_text);
    for (std::string line; std::getline(in, line);) {
        std::istringstream words(line);
        std::string id;
        if (words >> id && asked.count(id)) left.push_back(line);
    }
    return left;
}

// The job ids of queued() entries, each once.
std::vector<std::string> job_ids(const std::vector<std::string>& entries) {
    std::set<std::string> out;
    for (const auto& e : entries) out.insert(e.substr(0, e.find(' ')));
    return {out.begin(), out.end()};
}

// Record files under DIR/runs (a cheap progress count: no record is read).
size_t count_records(const std::string& dir) {
    size_t n = 0;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(runs_dir(dir), ec))
        n += e.path().extension() == ".json" && !is_atomic_temp_name(e.path().filename().string());
    return n;
}

std::string absolute(const std::string& path) {
    return fs::weakly_canonical(fs::absolute(path)).string();
}

// An #SBATCH value must be one word: sbatch splits those lines at blanks and cuts them at '#'.
void check_directive(const char* option, const std::string& value) {
    if (value.find_first_of(" \t\n#") != std::string::npos)
        throw Error(std::string(option) + " '" + value +
                    "': no blanks or '#' in an #SBATCH value (use --sbatch-arg=" + option +
                    "=... for anything else)");
}

// DIR/slurm/submit.lock, created exclusively: one submission into a folder at a time. A lock
// older than 10 minutes is a killed submit's and is taken over.
class SubmitLock {
public:
    explicit SubmitLock(const std::string& out_dir)
        : path_((fs::path(out_dir) / "slurm" / "submit.lock").string()) {
        fs::create_directories(fs::path(path_).parent_path());
        for (int attempt = 0; attempt < 2; ++attempt) {
            const int fd = ::open(path_.c_str(), O_CREAT | O_EXCL | O_WRONLY, 0644);
            if (fd >= 0) {
                const std::string who = std::to_string(::getpid()) + "\n";
                [[maybe_unused]] const ssize_t n = ::write(fd, who.data(), who.size());
                ::close(fd);
                return;
            }
            std::error_code ec;
            const auto t = fs::last_write_time(path_, ec);
            if (ec || fs::file_time_type::clock::now() - t < std::chrono::minutes(10)) break;
            fs::remove(path_, ec);
        }
        throw Error(path_ +
                    " exists: another `pcbench submit` into this folder is under way (if "
                    "none is, delete the file)");
    }
    ~SubmitLock() {
        std::error_code ec;
        fs::remove(path_, ec);
    }
    SubmitLock(const SubmitLock&) = delete;
    SubmitLock& operator=(const SubmitLock&) = delete;

private:
    std::string path_;
};

}  // namespace

int submit(SubmitOptions opt) {
    if (opt.cpus_per_task < 1) throw Error("--cpus-per-task must be at least 1");
    if (opt.threads < 1) throw Error("--threads must be at least 1");
    if (opt.threads > opt.cpus_per_task)
        throw Error("--threads " + std::to_string(opt.threads) + " is more than --cpus-per-task " +
                    std::to_string(opt.cpus_per_task) +
                    ": a task runs --jobs (cpus-per-task / threads) runs of --threads threads");
    check_directive("--partition", opt.partition);
    check_directive("--account", opt.account);
    check_directive("--time", opt.time);
    check_directive("--mem", opt.mem);
    for (const auto& a : opt.sbatch_args)
        if (a == "-M" || a.rfind("-M", 0) == 0 || a.rfind("--clusters", 0) == 0 ||
            a.rfind("--cluster", 0) == 0)
            throw Error("--sbatch-arg " + a +
                        ": pcbench submit works with the cluster it runs on (it asks squeue about "
                        "its jobs there); submit from a login node of the other cluster instead");
    opt.manifest = absolute(opt.manifest);
    const Plan plan = load_plan(opt.manifest);
    if (opt.out.empty()) opt.out = "results/" + plan.name;
    opt.out = absolute(opt.out);
    opt.binary = opt.binary.empty() ? self_executable() : absolute(opt.binary);
    if (!opt.baseline.empty()) {
        if (!fs::exists(opt.baseline)) throw Error(opt.baseline + ": no such baseline file");
        opt.baseline = absolute(opt.baseline);
    }
    if (plan.runs.empty()) throw Error(opt.manifest + ": the manifest plans no runs");

    SubmitState state;
    const bool resubmission = read_submit_state(opt.out, state);
    if (resubmission) {
        if (opt.tasks != 0 && opt.tasks != state.tasks)
            throw Error(opt.out + " was submitted as " + std::to_string(state.tasks) + " shards (" +
                        submit_state_path(opt.out) +
                        "); a resubmission runs the same shards: drop --tasks, or submit into a "
                        "new folder");
        if (state.manifest != opt.manifest)
            throw Error(opt.out + " holds the sweep of " + state.manifest + ", not of " +
                        opt.manifest + ": submit that manifest again, or use a new --out");
        if (opt.baseline.empty() && !state.baseline.empty()) {
            opt.baseline = state.baseline;  // the verdict keeps comparing against it
            std::cerr << "pcbench submit: comparing against the baseline of the first submission, "
                      << opt.baseline << "\n";
        }
    } else {
        state.tasks =
            opt.tasks != 0 ? opt.tasks : static_cast<int>(std::min<size_t>(8, plan.runs.size()));
        state.manifest = opt.manifest;
    }
    state.baseline = opt.baseline;
    const int n = state.tasks;

    const auto stored = load_records(opt.out);
    const std::vector<int> shards = shards_to_run(plan, stored, n);
    size_t to_run = 0;
    for (const auto& r : plan.runs) {
        const auto it = stored.find(r.run_id);
        to_run += it == stored.end() || !it->second.ok();
    }
    const std::string spec = array_spec(shards);
    const fs::path slurm_dir = fs::path(opt.out) / "slurm";
    const std::string shard_file = (slurm_dir / "shards.sh").string();
    const std::string collect_file = (slurm_dir / "collect.sh").string();
    const std::string shard_text = shards.empty() ? "" : shard_script(opt, plan.name, spec, n);
    const std::string collect_text = collect_script(opt, plan.name);
    const std::string shard_log = output_arg(opt, "shard-%a-job-%A.log");
    const std::string collect_log = output_arg(opt, "collect-job-%j.log");

    if (opt.dry_run) {
        std::cout << "# pcbench submit --dry-run: " << plan.runs.size() << " runs, " << to_run
                  << " without an ok record in " << opt.out << "; " << n << " shards";
        if (shards.empty())
            std::cout << ", none to run: only the collect job would be submitted\n";
        else
            std::cout << ", submitting " << shards.size() << " (" << spec << ")\n";
        std::cout << "# would write " << (shards.empty() ? "" : shard_file + " and ")
                  << collect_file << ", then run:\n";
        auto call = [&](const std::vector<std::string>& extra, const std::string& file) {
            std::cout << "#   sbatch --parsable";
            for (const auto& a : opt.sbatch_args) std::cout << " " << shell_quote(a);
            for (const auto& a : extra) std::cout << " " << shell_quote(a);
            std::cout << " " << shell_quote(file) << "\n";
        };
        if (!shards.empty()) call({shard_log}, shard_file);
        call(shards.empty()
                 ? std::vector<std::string>{collect_log}
                 : std::vector<std::string>{collect_log, "--dependency=afterany:<array job>"},
             collect_file);
        if (!shards.empty()) std::cout << "\n# " << shard_file << "\n" << shard_text;
        std::cout << "\n# " << collect_file << "\n" << collect_text;
        return 0;
    }

    const std::string sbatch_exe = require_tool("sbatch");
    const std::string squeue_exe = require_tool("squeue");
    const SubmitLock lock(opt.out);
    if (resubmission) {
        std::vector<std::string> earlier;
        for (const auto& s : state.submissions)
            for (const char* key : {"array_job", "collect_job"})
                if (s.contains(key) && s[key].is_string()) earlier.push_back(s[key]);
        const auto left = job_ids(queued(squeue_exe, earlier));
        if (!left.empty())
            throw Error("job(s) " + join(left, ", ") + " of an earlier submission into " + opt.out +
                        " are still queued or running (squeue -j " + join(left, ",") +
                        "): wait for them (they may complete the sweep) or scancel them, then "
                        "submit again");
        // No job of this folder runs now, so the run claims left are killed tasks' (the folder
        // is this submission's: docs/cluster.md): remove them, or a claim of another host's task
        // would hold its run for 48 h.
        std::error_code ec;
        size_t removed = 0;
        const fs::path claims = fs::path(opt.out) / "claims";
        if (fs::is_directory(claims, ec))
            for (const auto& e : fs::directory_iterator(claims, ec))
                removed += fs::remove(e.path(), ec);
        if (removed > 0)
            std::cerr << "pcbench submit: removed " << removed
                      << " run claim(s) left by tasks that no longer run\n";
    }
    fs::create_directories(logs_dir(opt));
    save_manifest(opt.out, plan);  // report and collect read DIR/manifest.json
    ojson entry = {{"submitted_at", utc_now_iso()},
                   {"shards", shards},
                   {"runs", to_run},
                   {"binary", opt.binary}};
    // Whatever was submitted is recorded before an error leaves this function.
    auto record_entry = [&] {
        state.submissions.push_back(entry);
        write_submit_state(opt.out, state);
    };
    std::string array_id;
    if (!shards.empty()) {
        atomic_write_string(shard_file, shard_text);
        array_id = sbatch(opt, sbatch_exe, {shard_log}, shard_file);
        entry["array_job"] = array_id;
    }
    atomic_write_string(collect_file, collect_text);
    std::vector<std::string> extra{collect_log};
    if (!array_id.empty()) extra.push_back("--dependency=afterany:" + array_id);
    std::string collect_id;
    try {
        collect_id = sbatch(opt, sbatch_exe, extra, collect_file);
    } catch (const Error& e) {
        record_entry();
        throw Error(std::string(e.what()) +
                    (array_id.empty()
                         ? std::string()
                         : " (the array job " + array_id + " was submitted; `pcbench collect " +
                               opt.out + "` after it ends)"));
    }
    entry["collect_job"] = collect_id;
    record_entry();

    if (shards.empty())
        std::cout << "pcbench submit: every run of " << plan.name << " is stored ok; collect job "
                  << collect_id;
    else
        std::cout << "pcbench submit: array job " << array_id << " (shards " << spec << " of " << n
                  << ", " << to_run << " of " << plan.runs.size() << " runs) and collect job "
                  << collect_id << " (afterany)";
    std::cout << "; logs in " << logs_dir(opt) << ", verdict in "
              << (fs::path(opt.out) / "verdict.json").string() << "\n";
    if (!opt.wait) {
        std::cout << "pcbench submit: follow with `squeue -j "
                  << (array_id.empty() ? collect_id : array_id + "," + collect_id)
                  << "`; after failures or cancellations, the same command submits what is left\n";
        return 0;
    }

    // --wait: poll squeue (sbatch --wait polls at 2, 10, 42 s, then every 32 s) at 0.25 s, 0.5 s,
    // 1 s, then every poll_s (2 s), with a progress
    // line every 30 s: records written, and what Slurm says of the jobs.
    auto last_note = std::chrono::steady_clock::now();
    const auto started = last_note;
    double pause = std::min(opt.poll_s, 0.25);
    std::vector<std::string> mine{collect_id};
    if (!array_id.empty()) mine.push_back(array_id);
    for (;;) {
        const auto left = queued(squeue_exe, mine);
        bool collect_left = false;
        for (const auto& e : left) collect_left |= e.substr(0, e.find(' ')) == collect_id;
        if (!collect_left) break;
        const auto now = std::chrono::steady_clock::now();
        if (now - last_note > std::chrono::seconds(30)) {
            last_note = now;
            std::map<std::string, size_t> states;  // "array PENDING (Priority)" -> tasks
            for (const auto& e : left) {
                std::istringstream w(e);
                std::string id, st, reason;
                w >> id >> st >> reason;
                states[(id == collect_id ? "collect " : "tasks ") + st +
                       (reason.empty() || reason == "None" ? "" : " (" + reason + ")")]++;
            }
            std::cerr << "pcbench submit: waiting for collect job " << collect_id << " after "
                      << std::chrono::duration_cast<std::chrono::seconds>(now - started).count()
                      << " s: " << count_records(opt.out) << "/" << plan.runs.size() << " records;";
            for (const auto& [what, count] : states) std::cerr << " " << count << " " << what;
            std::cerr << "\n";
        }
        std::this_thread::sleep_for(std::chrono::duration<double>(pause));
        pause = std::min(opt.poll_s, 2 * pause);  // 0.25 s at first: short sweeps end early
    }
    const std::string verdict_path = (fs::path(opt.out) / "verdict.json").string();
    ojson v;
    try {
        v = ojson::parse(read_file(verdict_path));
    } catch (const std::exception&) {
        v = nullptr;
    }
    if (!v.is_object() || !v.contains("job") || v["job"] != collect_id)
        throw Error("collect job " + collect_id + " ended without writing its verdict to " +
                    verdict_path + " (cancelled, or it failed: see " + logs_dir(opt) +
                    "/collect-job-" + collect_id + ".log); `pcbench collect " + opt.out +
                    "` writes it here");
    std::cout << "pcbench submit: verdict " << v.value("verdict", std::string("?")) << ": "
              << v.value("ok", 0) << "/" << v.value("planned", 0) << " runs ok";
    if (v.value("regressions", 0) > 0) std::cout << ", " << v["regressions"] << " regression(s)";
    std::cout << " (" << verdict_path << ")\n";
    return v.value("verdict", std::string()) == "ok" ? 0 : 1;
}

int collect_sweep(const std::string& out_dir, const std::string& baseline, const std::string& job) {
    if (!fs::exists(fs::path(out_dir) / "manifest.json"))
        throw Error(out_dir +
                    ": no manifest.json here; is this a folder written by `pcbench run`?");
    std::vector<RunRecord> records;
    cli::report(out_dir, "md,csv,tex", &records);  // runs.csv, tables, claims, plot data
    ojson not_ok = ojson::object();
    size_t ok = 0, missing = 0;
    SubmitState state;
    const bool submitted = read_submit_state(out_dir, state);
    std::set<int> bad_shards;
    for (size_t i = 0; i < records.size(); ++i) {
        const auto& r = records[i];
        if (r.ok()) {
            ++ok;
            continue;
        }
        missing += r.status == status::missing;
        not_ok[r.status] = not_ok.value(r.status, 0) + 1;
        if (submitted) bad_shards.insert(shard_of(r.run_id, state.tasks));
    }
    size_t regressions = 0;
    if (!baseline.empty()) {
        const CompareResult res = compare_to_baseline_file(records, baseline);
        regressions = res.regressions;
        atomic_write_string((fs::path(out_dir) / "compare.md").string(), res.markdown);
        std::cout << res.markdown;
    } else {
        std::error_code ec;  // an earlier compare.md would speak for other records
        fs::remove(fs::path(out_dir) / "compare.md", ec);
    }
    const char* verdict = ok == records.size() ? (regressions > 0 ? "regressions" : "ok")
                          : missing == records.size() - ok ? "incomplete"
                                                           : "failed";
    ojson v = {{"verdict", verdict},
               {"planned", records.size()},
               {"ok", ok},
               {"not_ok", not_ok},
               {"missing", missing},
               {"regressions", regressions},
               {"baseline", baseline.empty() ? ojson(nullptr) : ojson(baseline)},
               {"job", job.empty() ? ojson(nullptr) : ojson(job)},
               {"written_at", utc_now_iso()}};
    if (submitted) {
        v["shards"] = state.tasks;
        v["shards_not_ok"] = std::vector<int>(bad_shards.begin(), bad_shards.end());
    }
    atomic_write_string((fs::path(out_dir) / "verdict.json").string(), v.dump(2) + "\n");
    std::cerr << "pcbench collect: verdict " << verdict << ": " << ok << "/" << records.size()
              << " runs ok";
    for (const auto& [st, count] : not_ok.items()) std::cerr << ", " << count << " " << st;
    if (!baseline.empty()) std::cerr << ", " << regressions << " regression(s)";
    std::cerr << " (" << (fs::path(out_dir) / "verdict.json").string() << ")";
    if (ok != records.size())
        std::cerr << "; "
                  << (submitted ? "`pcbench submit` with the same manifest and --out"
                                : "`pcbench run` with the same manifest and --out")
                  << " runs what is left";
    std::cerr << "\n";
    return std::string(verdict) == "ok" ? 0 : 1;
}

}  // namespace pcb
