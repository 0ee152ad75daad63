// `pcbench submit` and `pcbench collect` without a cluster: the array list, the shards a
// resubmission runs, the stored shard count, the scripts, and the whole flow against a stand-in
// sbatch/squeue (a shell script on PATH that runs each array task and the collect job at once,
// as a one-node Slurm would), plus the errors for a missing or refusing sbatch and for jobs still
// queued. Four concurrent shard processes writing one folder, collected, equal one local run bit
// for bit. The real Slurm is tests/slurm/test_submit.py (root only).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <set>

#include "harness/identity.hpp"
#include "harness/manifest.hpp"
#include "harness/store.hpp"
#include "harness/submit.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using pcb::ojson;
using pcb::test::CommandResult;

TEST(Submit, ArraySpecJoinsRunsOfThreeOrMore) {
    EXPECT_EQ(pcb::array_spec({}), "");
    EXPECT_EQ(pcb::array_spec({0, 1, 2, 3}), "0-3");
    EXPECT_EQ(pcb::array_spec({1, 3}), "1,3");
    EXPECT_EQ(pcb::array_spec({0, 1, 3, 5, 6, 7, 9}), "0,1,3,5-7,9");
    EXPECT_EQ(pcb::array_spec({7}), "7");
}

namespace {

const std::string kQuickstart = std::string(PCB_SOURCE_DIR) + "/experiments/quickstart.json";

// A record of `run` with the given status (only what shards_to_run reads).
pcb::RunRecord record_of(const pcb::Run& run, const char* st) {
    pcb::RunRecord r;
    r.run_id = run.run_id;
    r.status = st;
    return r;
}

}  // namespace

TEST(Submit, ShardsToRunAreThoseWithARunNotStoredOk) {
    const pcb::Plan p = pcb::load_plan(kQuickstart);
    ASSERT_EQ(p.runs.size(), 15u);
    std::map<std::string, pcb::RunRecord> stored;
    // Nothing stored: every shard that holds a run (15 runs over 4 shards hold all 4 here).
    std::set<int> holding;
    for (const auto& r : p.runs) holding.insert(pcb::shard_of(r.run_id, 4));
    EXPECT_EQ(pcb::shards_to_run(p, stored, 4), std::vector<int>(holding.begin(), holding.end()));
    // All ok but one failed and one missing: exactly their shards.
    for (const auto& r : p.runs) stored[r.run_id] = record_of(r, pcb::status::ok);
    EXPECT_TRUE(pcb::shards_to_run(p, stored, 4).empty());
    stored[p.runs[3].run_id].status = pcb::status::failed;
    stored.erase(p.runs[11].run_id);
    std::set<int> expect{pcb::shard_of(p.runs[3].run_id, 4), pcb::shard_of(p.runs[11].run_id, 4)};
    EXPECT_EQ(pcb::shards_to_run(p, stored, 4), std::vector<int>(expect.begin(), expect.end()));
    // A timeout or crash counts like a failure.
    stored[p.runs[3].run_id].status = pcb::status::timeout;
    EXPECT_EQ(pcb::shards_to_run(p, stored, 4), std::vector<int>(expect.begin(), expect.end()));
}

TEST(Submit, ScriptsHoldAbsolutePathsTheShardAndTheOptions) {
    pcb::SubmitOptions o;
    o.manifest = "/data/exp dir/m.json";
    o.out = "/scratch/res";
    o.binary = "/opt/pcbench";
    o.cpus_per_task = 4;
    o.threads = 2;
    o.partition = "short";
    o.time = "1:00:00";
    o.mem = "8G";
    o.account = "lab";
    o.baseline = "/data/base.json";
    const std::string s = pcb::shard_script(o, "my exp", "1,3", 4);
    EXPECT_NE(s.find("#SBATCH --array=1,3\n"), std::string::npos) << s;
    EXPECT_NE(s.find("#SBATCH --job-name=pcbench-my_exp\n"), std::string::npos) << s;
    // The log goes on sbatch's command line (#SBATCH lines split at blanks), not here.
    EXPECT_EQ(s.find("#SBATCH --output"), std::string::npos) << s;
    EXPECT_NE(s.find("# Log of task I: /scratch/res/slurm/logs/shard-I-job-<array job>.log"),
              std::string::npos)
        << s;
    for (const char* line :
         {"#SBATCH --cpus-per-task=4\n", "#SBATCH --partition=short\n", "#SBATCH --time=1:00:00\n",
          "#SBATCH --mem=8G\n", "#SBATCH --account=lab\n"})
        EXPECT_NE(s.find(line), std::string::npos) << line << " in\n" << s;
    // cpus 4 / threads 2 = 2 runs at a time; the shard count is the stored N, not the array size.
    EXPECT_NE(s.find("exec '/opt/pcbench' run '/data/exp dir/m.json' --out '/scratch/res' --shard "
                     "\"$SLURM_ARRAY_TASK_ID/4\" --jobs 2 --threads 2\n"),
              std::string::npos)
        << s;
    const std::string c = pcb::collect_script(o, "my exp");
    EXPECT_NE(c.find("exec '/opt/pcbench' collect '/scratch/res' --job \"$SLURM_JOB_ID\" "
                     "--baseline '/data/base.json'\n"),
              std::string::npos)
        << c;
    EXPECT_EQ(c.find("--array"), std::string::npos) << c;
}

class SubmitCli : public pcb::test::TempDirTest {
protected:
    void SetUp() override {
        TempDirTest::SetUp();
        bin_ = path("bin");
        fs::create_directories(bin_);
        // A stand-in sbatch: logs its arguments, prints the next job id, and runs the script at
        // once (each array task with SLURM_ARRAY_TASK_ID, the collect job with SLURM_JOB_ID,
        // unless $dir/skip_collect exists); refuses when $dir/refuse exists. The stand-in squeue
        // lists each asked id that $dir/queued holds as "ID COUNT", COUNT more times, and, as a
        // real one does once every asked job has left the controller, fails with "Invalid job
        // id specified" when $dir/purged exists.
        write_script("sbatch", R"(#!/bin/sh
d=")" + path("") + R"("
echo "$*" >> "$d/sbatch.log"
if [ -e "$d/refuse" ]; then echo "sbatch: error: Batch job submission failed: Invalid partition name specified" >&2; exit 1; fi
for a; do script=$a; done
n=$(cat "$d/counter" 2>/dev/null || echo 100); n=$((n+1)); echo $n > "$d/counter"
spec=$(sed -n 's/^#SBATCH --array=//p' "$script")
if [ -n "$spec" ]; then
  for part in $(echo "$spec" | tr , ' '); do
    case $part in *-*) list=$(seq "${part%-*}" "${part#*-}");; *) list=$part;; esac
    for i in $list; do SLURM_ARRAY_TASK_ID=$i bash "$script" >> "$d/tasks.log" 2>&1; done
  done
elif [ ! -e "$d/skip_collect" ]; then
  SLURM_JOB_ID=$n bash "$script" >> "$d/collect.log" 2>&1
fi
echo "$n"
)");
        write_script("squeue", R"(#!/bin/sh
d=")" + path("") + R"("
echo "$*" >> "$d/squeue.log"
if [ -e "$d/purged" ]; then echo "slurm_load_jobs error: Invalid job id specified" >&2; exit 1; fi
ids=""
while [ $# -gt 0 ]; do case $1 in -j) ids=$2; shift;; esac; shift; done
[ -e "$d/queued" ] || exit 0
: > "$d/queued.new"
while read -r id count; do
  case ",$ids," in *",$id,"*) if [ "$count" -gt 0 ]; then echo "$id PENDING Priority"; count=$((count-1)); fi;; esac
  echo "$id $count" >> "$d/queued.new"
done < "$d/queued"
mv "$d/queued.new" "$d/queued"
)");
    }
    void write_script(const std::string& name, const std::string& text) {
        const std::string file = bin_ + "/" + name;
        pcb::test::write_text(file, text);
        fs::permissions(file, fs::perms::owner_all);
    }
    // pcbench with the stand-ins first on PATH; without them (with_tools false) PATH names only
    // a folder that does not exist: no Slurm (a real one may be installed on this machine).
    CommandResult cli(const std::vector<std::string>& args, bool with_tools = true) const {
        std::vector<std::string> argv{
            "/usr/bin/env", "PATH=" + (with_tools ? bin_ + ":/usr/bin:/bin" : path("no-tools")),
            PCB_CLI};
        argv.insert(argv.end(), args.begin(), args.end());
        return pcb::test::run_command(argv);
    }
    static ojson read_json(const std::string& file) { return ojson::parse(read_bytes(file)); }
    std::string bin_;
};

namespace {

// Every record's metrics, by run id (the numbers the tables are made of), but the wall-time
// metric time_s (and its per-stage parts): a measurement, not a result.
std::map<std::string, pcb::NamedValues> metrics_of(const std::string& dir) {
    std::map<std::string, pcb::NamedValues> out;
    for (auto& [id, r] : pcb::load_records(dir)) {
        r.metrics.erase_if_name([](const std::string& n) { return n.rfind("time_s", 0) == 0; });
        out[id] = r.metrics;
    }
    return out;
}

void expect_same_metrics(const std::string& a, const std::string& b) {
    const auto ma = metrics_of(a), mb = metrics_of(b);
    ASSERT_EQ(ma.size(), mb.size());
    for (const auto& [id, m] : ma) {
        ASSERT_TRUE(mb.count(id)) << id;
        EXPECT_TRUE(m == mb.at(id)) << id << ": metrics differ between " << a << " and " << b;
        EXPECT_FALSE(m.empty()) << id;
    }
}

}  // namespace

TEST_F(SubmitCli, SubmitsTheArrayAndTheCollectJobAndResubmitsOnlyWhatIsLeft) {
    // A folder name with a blank and a '%' (sbatch's pattern character): the logs' --output
    // goes on the command line with the '%' doubled.
    const std::string out = path("res dir%1");
    // squeue lists the collect job (102) for two polls: --wait polls on until it is gone.
    pcb::test::write_text(path("queued"), "102 2\n");
    CommandResult r = cli({"submit", kQuickstart, "--out", out, "--tasks", "4", "--wait",
                           "--sbatch-arg=--qos=test", "--time", "5:00"});
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.out.find("verdict ok: 15/15 runs ok"), std::string::npos) << r.output;
    EXPECT_EQ(read_bytes(path("queued")), "102 0\n");
    const std::string calls = read_bytes(path("sbatch.log"));
    const std::string logs = path("res dir%%1") + "/slurm/logs/";
    EXPECT_NE(calls.find("--parsable --qos=test --output=" + logs + "shard-%a-job-%A.log " + out +
                         "/slurm/shards.sh"),
              std::string::npos)
        << calls;
    EXPECT_NE(calls.find("--output=" + logs + "collect-job-%j.log"), std::string::npos) << calls;
    EXPECT_NE(calls.find("--dependency=afterany:101 " + out + "/slurm/collect.sh"),
              std::string::npos)
        << calls;
    const ojson v = read_json(out + "/verdict.json");
    EXPECT_EQ(v["verdict"], "ok");
    EXPECT_EQ(v["job"], "102");
    EXPECT_EQ(v["planned"], 15);
    EXPECT_TRUE(fs::exists(out + "/runs.csv"));
    const ojson state = read_json(out + "/slurm/submit.json");
    EXPECT_EQ(state["tasks"], 4);
    ASSERT_EQ(state["submissions"].size(), 1u);
    EXPECT_EQ(state["submissions"][0]["array_job"], "101");
    EXPECT_EQ(state["submissions"][0]["collect_job"], "102");

    // The same sweep run locally: the same metrics, bit for bit.
    r = cli({"run", kQuickstart, "--out", path("local"), "--jobs", "2", "--quiet"});
    ASSERT_EQ(r.status, 0) << r.output;
    expect_same_metrics(out, path("local"));

    // A resubmission keeps N: another --tasks is an error naming the stored count.
    r = cli({"submit", kQuickstart, "--out", out, "--tasks", "5"});
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.err.find("was submitted as 4 shards"), std::string::npos) << r.output;

    // One run's record removed and one made failed: only their shards go again, as shards of 4.
    const pcb::Plan p = pcb::load_plan(kQuickstart);
    fs::remove(pcb::record_path(out, p.runs[2].run_id));
    const std::string failed_file = pcb::record_path(out, p.runs[9].run_id);
    ojson rec = read_json(failed_file);
    rec["status"] = "failed";
    rec["error"] = "made to fail by the test";
    pcb::test::write_text(failed_file, rec.dump(2));
    std::set<int> expect{pcb::shard_of(p.runs[2].run_id, 4), pcb::shard_of(p.runs[9].run_id, 4)};
    r = cli({"collect", out});
    EXPECT_EQ(r.status, 1) << r.output;
    ojson v2 = read_json(out + "/verdict.json");
    EXPECT_EQ(v2["verdict"], "failed");
    EXPECT_EQ(v2["missing"], 1);
    EXPECT_EQ(v2["not_ok"]["failed"], 1);
    EXPECT_EQ(v2["shards_not_ok"], ojson(std::vector<int>(expect.begin(), expect.end())));
    r = cli({"submit", kQuickstart, "--out", out, "--dry-run"});
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.out.find("2 without an ok record"), std::string::npos) << r.output;
    r = cli({"submit", kQuickstart, "--out", out, "--wait"});
    ASSERT_EQ(r.status, 0) << r.output;
    const ojson state2 = read_json(out + "/slurm/submit.json");
    ASSERT_EQ(state2["submissions"].size(), 2u);
    EXPECT_EQ(state2["submissions"][1]["shards"],
              ojson(std::vector<int>(expect.begin(), expect.end())));
    EXPECT_EQ(state2["submissions"][1]["runs"], 2);
    const std::string shards = read_bytes(out + "/slurm/shards.sh");
    EXPECT_NE(shards.find("/4\""), std::string::npos) << shards;
    expect_same_metrics(out, path("local"));

    // Everything ok: only the collect job is submitted.
    r = cli({"submit", kQuickstart, "--out", out, "--wait"});
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.out.find("every run of quickstart is stored ok"), std::string::npos) << r.output;
    const ojson state3 = read_json(out + "/slurm/submit.json");
    EXPECT_FALSE(state3["submissions"][2].contains("array_job"));
}

TEST_F(SubmitCli, ClearErrorsForNoSbatchARefusalAndJobsStillQueued) {
    const std::string out = path("res");
    CommandResult r = cli({"submit", kQuickstart, "--out", out}, false);
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.err.find("sbatch not found on PATH"), std::string::npos) << r.output;
    EXPECT_NE(r.err.find("--shard I/N"), std::string::npos) << r.output;

    pcb::test::write_text(path("refuse"), "");
    r = cli({"submit", kQuickstart, "--out", out, "--partition", "nosuch"});
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.err.find("sbatch failed"), std::string::npos) << r.output;
    EXPECT_NE(r.err.find("Invalid partition name specified"), std::string::npos) << r.output;
    fs::remove(path("refuse"));

    // Submitted (the stand-in runs it), then squeue says the array job is still there.
    r = cli({"submit", kQuickstart, "--out", out, "--tasks", "3"});
    ASSERT_EQ(r.status, 0) << r.output;
    const ojson state = read_json(out + "/slurm/submit.json");
    pcb::test::write_text(path("queued"),
                          state["submissions"][0]["array_job"].get<std::string>() + " 1\n");
    r = cli({"submit", kQuickstart, "--out", out});
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.err.find("still queued or running"), std::string::npos) << r.output;
    // Once Slurm has forgotten the jobs, squeue fails with "Invalid job id": none is queued.
    pcb::test::write_text(path("purged"), "");
    r = cli({"submit", kQuickstart, "--out", out});
    EXPECT_EQ(r.status, 0) << r.output;
    fs::remove(path("purged"));
    // A collect job that never ran (cancelled): --wait finds the old verdict and says so.
    pcb::test::write_text(path("skip_collect"), "");
    r = cli({"submit", kQuickstart, "--out", out, "--wait"});
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.err.find("ended without writing its verdict"), std::string::npos) << r.output;
    fs::remove(path("skip_collect"));
    // --clusters would need squeue -M: refused with what to do instead.
    r = cli({"submit", kQuickstart, "--out", out, "--sbatch-arg=--clusters=other"});
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.err.find("submit from a login node of the other cluster"), std::string::npos)
        << r.output;

    // --dry-run writes nothing and calls nothing.
    const std::string fresh = path("fresh");
    const size_t calls = read_bytes(path("sbatch.log")).size();
    r = cli({"submit", kQuickstart, "--out", fresh, "--dry-run"}, false);
    ASSERT_EQ(r.status, 0) << r.output;
    std::set<int> holding;  // default N = min(8, 15 runs); a shard may hold none
    for (const auto& run : pcb::load_plan(kQuickstart).runs)
        holding.insert(pcb::shard_of(run.run_id, 8));
    const std::string spec = pcb::array_spec({holding.begin(), holding.end()});
    EXPECT_NE(r.out.find("#SBATCH --array=" + spec + "\n"), std::string::npos) << r.output;
    EXPECT_NE(r.out.find("--shard \"$SLURM_ARRAY_TASK_ID/8\""), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(fresh));
    EXPECT_EQ(read_bytes(path("sbatch.log")).size(), calls);

    // --threads above --cpus-per-task, a missing baseline: errors before anything is submitted.
    r = cli({"submit", kQuickstart, "--out", fresh, "--threads", "4", "--cpus-per-task", "2"});
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.err.find("--threads 4 is more than --cpus-per-task 2"), std::string::npos)
        << r.output;
    r = cli({"submit", kQuickstart, "--out", fresh, "--baseline", path("none.json")});
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.err.find("no such baseline file"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(fresh));
}

TEST_F(SubmitCli, FourConcurrentShardsWriteOneFolderAndCollectEqualsOneRun) {
    const std::string shared = path("shared");
    // Four shard processes at once, and shard 2 twice (the run claims keep each run to one
    // process); none writes runs.csv.
    std::vector<int> pids;
    for (int i : {0, 1, 2, 3, 2})
        pids.push_back(
            pcb::test::spawn_command({PCB_CLI, "run", kQuickstart, "--out", shared, "--shard",
                                      std::to_string(i) + "/4", "--quiet"},
                                     path("shard" + std::to_string(pids.size()) + ".log")));
    for (int pid : pids) {
        int st = 0;
        ASSERT_EQ(waitpid(pid, &st, 0), pid);
        EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
    }
    EXPECT_FALSE(fs::exists(shared + "/runs.csv")) << "a shard wrote runs.csv";
    CommandResult r = cli({"collect", shared}, false);
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_TRUE(fs::exists(shared + "/runs.csv"));
    EXPECT_EQ(read_json(shared + "/verdict.json")["verdict"], "ok");
    EXPECT_TRUE(read_json(shared + "/verdict.json")["job"].is_null());
    r = cli({"run", kQuickstart, "--out", path("local"), "--quiet"}, false);
    ASSERT_EQ(r.status, 0) << r.output;
    expect_same_metrics(shared, path("local"));
    // Nothing but records and the manifest's files: no temporary file, no claim left.
    for (const auto& e : fs::recursive_directory_iterator(shared))
        EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
    EXPECT_TRUE(fs::is_empty(shared + "/claims"));
}
