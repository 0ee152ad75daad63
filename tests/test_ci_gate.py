"""The CI metric gate (scripts/ci-gate = pcbench run + pcbench compare against reports/baselines)
on experiments/ci/ransac_iterations.json: it passes on the committed configuration; it fails when
one method is configured worse on purpose (RANSAC confidence 0.5 instead of 0.99: fewer trials, so
more failed pairs); and it fails when a stored value gets worse under the same configuration (a
simulated code regression: one pair's RTE raised by 0.5 m), naming that value.

Usage: test_ci_gate.py PCBENCH SOURCE_DIR"""
import glob
import json
import shutil
import subprocess
import sys
import tempfile

pcbench, src = sys.argv[1], sys.argv[2]
manifest = src + "/experiments/ci/ransac_iterations.json"
baseline = src + "/reports/baselines/ransac_iterations.json"


def run(path, out):
    subprocess.run([pcbench, "run", path, "--out", out, "--jobs", "2", "--quiet"], check=False)


def compare(out):
    r = subprocess.run([pcbench, "compare", out, "--baseline", baseline],
                       capture_output=True, text=True)
    return r.returncode, r.stdout + r.stderr


with tempfile.TemporaryDirectory() as d:
    run(manifest, d + "/ok")
    code, text = compare(d + "/ok")
    assert code == 0, "the committed configuration must pass its baseline:\n" + text

    m = json.load(open(manifest))
    m["stages"]["registration"][0]["params"]["confidence"] = 0.5
    json.dump(m, open(d + "/worse.json", "w"))
    run(d + "/worse.json", d + "/worse")
    code, text = compare(d + "/worse")
    assert code == 1, "a worse RANSAC configuration must fail the gate:\n" + text

    shutil.copytree(d + "/ok", d + "/tampered")
    for path in sorted(glob.glob(d + "/tampered/runs/*.json")):
        r = json.load(open(path))
        if r.get("status") == "ok" and r["metrics"].get("success") == 1:
            r["metrics"]["rte_m_ok"] += 0.5
            json.dump(r, open(path, "w"))
            break
    else:
        raise AssertionError("no successful pair to tamper with")
    code, text = compare(d + "/tampered")
    assert code == 1 and "rte_m_ok" in text, "a worse RTE must fail the gate:\n" + text
print("ci gate: passes on the committed code, fails on a worse configuration and a worse value")
