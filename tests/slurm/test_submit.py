#!/usr/bin/python3
"""`pcbench submit` against a real one-node Slurm (scripts/slurm-local: munge + slurmctld +
slurmd from Debian's packages). Needs root: without it this exits 77, which ctest counts as
skipped (never passed). CI runs as root, so CI always runs it.

Checks, each sweep as an array of 4 tasks on this machine's CPUs:
  1. the quickstart and the CI variant of usip_repeatability (with its baseline): the verdict is
     ok and every metric equals a local `pcbench run` of the same manifest bit for bit;
  2. a method made to fail (an external filter that fails while a flag file exists): the collect
     job reports the failed runs and the shards that hold them; a resubmission runs only those
     shards and completes the sweep;
  3. a task cancelled mid-run (scancel of the array): the records already written stay as they
     were, the collect job reports the missing runs, a resubmission completes the sweep.

usage: test_submit.py PCBENCH SOURCE_DIR
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

PCBENCH, ROOT = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
SLURM_LOCAL = os.path.join(ROOT, "scripts", "slurm-local")
ENV = dict(os.environ, PATH=os.environ.get("PATH", "/usr/bin:/bin") + ":/usr/sbin:/sbin")


def log(msg):
    print(f"[test_submit {time.strftime('%H:%M:%S')}] {msg}", flush=True)


def sh(*args, check=True, **kw):
    r = subprocess.run(list(args), env=ENV, capture_output=True, text=True, **kw)
    if check and r.returncode != 0:
        raise AssertionError(f"{' '.join(args)} exited {r.returncode}:\n{r.stdout}\n{r.stderr}")
    return r


def metrics(folder):
    """{run_id: metrics} of every record, without the wall-time metric time_s (and its parts)."""
    out = {}
    runs = os.path.join(folder, "runs")
    for name in os.listdir(runs):
        if name.endswith(".json"):
            with open(os.path.join(runs, name)) as f:
                r = json.load(f)
            out[r["run_id"]] = {k: v for k, v in r["metrics"].items()
                                if not k.startswith("time_s")}
    return out


def records(folder):
    return {n: open(os.path.join(folder, "runs", n)).read()
            for n in os.listdir(os.path.join(folder, "runs")) if n.endswith(".json")}


def verdict(folder):
    with open(os.path.join(folder, "verdict.json")) as f:
        return json.load(f)


def submissions(folder):
    with open(os.path.join(folder, "slurm", "submit.json")) as f:
        return json.load(f)["submissions"]


def gone(job, timeout_s=300):
    """Waits until squeue no longer lists `job`."""
    t0 = time.time()
    while sh("squeue", "-h", "-j", job, "-o", "%i", check=False).stdout.strip():
        if time.time() - t0 > timeout_s:
            raise AssertionError(f"job {job} still queued after {timeout_s} s")
        time.sleep(0.5)


def submit(manifest, out, *extra, wait=True, expect=0):
    args = [PCBENCH, "submit", manifest, "--out", out, "--tasks", "4"] + list(extra)
    if wait:
        args.append("--wait")
    t0 = time.time()
    r = sh(*args, check=False)
    log(f"submit {os.path.basename(manifest)}{' --wait' if wait else ''}: exit {r.returncode} "
        f"in {time.time() - t0:.1f} s: {r.stdout.strip().splitlines()[-1] if r.stdout else ''}")
    if r.returncode != expect:
        raise AssertionError(f"submit exited {r.returncode}, expected {expect}:\n{r.stdout}\n"
                             f"{r.stderr}")
    return r


def same_as_local(manifest, out, work):
    local = os.path.join(work, "local-" + os.path.basename(out))
    sh(PCBENCH, "run", manifest, "--out", local, "--jobs", "2", "--quiet")
    a, b = metrics(out), metrics(local)
    assert a.keys() == b.keys(), f"{out}: other runs than a local run"
    diff = [k for k in a if a[k] != b[k]]
    assert not diff, f"{out}: metrics of {len(diff)} runs differ from a local run, e.g. {diff[0]}"
    assert all(a[k] for k in a), "a record without metrics"
    log(f"{os.path.basename(out)}: {len(a)} runs, every metric equal to a local run's")


def external_manifest(path, command, noise):
    """An external filter and a voxel grid over bunny samples of the given noise levels (2 runs
    per level)."""
    m = {
        "name": os.path.splitext(os.path.basename(path))[0],
        "description": "test_submit.py: an external filter and a voxel grid over noise levels",
        "seed": 5,
        "dataset": {"generator": "mesh_sample", "label": "bunny σ={noise_sigma}",
                    "params": {"mesh": "bunny00", "points": 2000, "gt_points": 2000},
                    "grid": {"noise_sigma": noise}},
        "stages": {"filter": [{"method": "external_filter", "label": "ext",
                               "params": {"command": command, "input_format": "xyz",
                                          "output_format": "xyz"}},
                              {"method": "voxel_grid", "params": {"leaf_m": 0.01}}]},
        "metrics": ["chamfer_l1_avg"],
    }
    with open(path, "w") as f:
        json.dump(m, f, indent=1)
    return path


def main():
    if os.geteuid() != 0:
        print("SKIPPED: needs root (slurmd runs jobs as their user): run as root to test "
              "pcbench submit against a real Slurm", flush=True)
        return 77
    # A cluster that was up before (a developer's) is left up; one this test starts is stopped.
    status = sh(SLURM_LOCAL, "status", check=False).stdout
    was_running = "slurmd: running" in status
    t0 = time.time()
    sh(SLURM_LOCAL, "start")
    log(f"one-node Slurm up in {time.time() - t0:.1f} s")
    work = tempfile.mkdtemp(prefix="pcb-slurm-test-", dir="/var/tmp")
    try:
        # 1. Two manifests, as arrays of 4 tasks; the CI variant against its baseline.
        quick = os.path.join(ROOT, "experiments", "quickstart.json")
        out = os.path.join(work, "quick start")  # a blank in the folder: quoted everywhere
        submit(quick, out)
        assert verdict(out)["verdict"] == "ok", verdict(out)
        assert len(submissions(out)[0]["shards"]) >= 3, submissions(out)
        same_as_local(quick, out, work)

        ci = os.path.join(ROOT, "experiments", "ci", "usip_repeatability.json")
        out = os.path.join(work, "ci_usip_repeatability")
        submit(ci, out, "--baseline", os.path.join(ROOT, "reports", "baselines",
                                                   "usip_repeatability.json"),
               "--cpus-per-task", "1")
        v = verdict(out)
        planned = len(sh(PCBENCH, "plan", "--json", ci).stdout.splitlines())
        assert v["verdict"] == "ok" and v["regressions"] == 0 and v["planned"] == planned, v
        assert os.path.exists(os.path.join(out, "compare.md"))
        assert os.path.exists(os.path.join(out, "runs.csv"))
        same_as_local(ci, out, work)

        # 2. A method made to fail while a flag file (outside the manifest's folder, so not in
        # the run ids) exists: the collect job reports it; a resubmission completes the sweep.
        flags = os.path.join(work, "flags")
        os.makedirs(flags)
        flag = os.path.join(flags, "fail")
        open(flag, "w").close()
        mdir = os.path.join(work, "manifests")
        os.makedirs(mdir)
        failing = external_manifest(os.path.join(mdir, "failing.json"),
                                    f"test ! -e {flag} && cp {{input}} {{output}}", [0.0, 0.002,
                                                                                      0.005])
        out = os.path.join(work, "failing")
        submit(failing, out, expect=1)
        v = verdict(out)
        assert v["verdict"] == "failed" and v["not_ok"].get("failed") == 3 and v["ok"] == 3, v
        bad = v["shards_not_ok"]
        assert bad, v
        os.remove(flag)
        submit(failing, out)
        assert submissions(out)[1]["shards"] == bad, (submissions(out), bad)
        assert verdict(out)["verdict"] == "ok", verdict(out)
        same_as_local(failing, out, work)

        # 3. scancel mid-run: every run sleeps 3 s; 12 runs in 4 tasks on the 2 CPUs.
        slow = external_manifest(os.path.join(mdir, "slow.json"),
                                 "sleep 3 && cp {input} {output}",
                                 [0.0, 0.001, 0.002, 0.003, 0.004, 0.005])
        out = os.path.join(work, "slow")
        submit(slow, out, wait=False)
        first = submissions(out)[0]
        t0 = time.time()
        while len(records(out) if os.path.isdir(os.path.join(out, "runs")) else {}) < 2:
            if time.time() - t0 > 120:
                raise AssertionError("no record within 120 s")
            time.sleep(0.2)
        sh("scancel", first["array_job"])
        log(f"scancel {first['array_job']} after {len(records(out))} records")
        gone(first["array_job"])
        gone(first["collect_job"])
        kept = records(out)
        v = verdict(out)
        assert v["verdict"] == "incomplete" and v["missing"] > 0 and v["ok"] == len(kept), v
        log(f"after the cancel: {v['ok']} ok, {v['missing']} missing (shards {v['shards_not_ok']})")
        submit(slow, out)
        assert verdict(out)["verdict"] == "ok", verdict(out)
        now = records(out)
        assert all(now[k] == kept[k] for k in kept), "a record written before the cancel changed"
        assert submissions(out)[1]["shards"] == v["shards_not_ok"], submissions(out)
        same_as_local(slow, out, work)
        log(f"all checks passed in {time.time() - t0:.0f} s of the last one")
        return 0
    finally:
        shutil.rmtree(work, ignore_errors=True)
        if not was_running:
            sh(SLURM_LOCAL, "stop", check=False)


if __name__ == "__main__":
    sys.exit(main())
