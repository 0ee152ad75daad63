"""Failing programs for tests/test_external.cpp. usage: misbehave.py MODE INPUT OUTPUT [PIDFILE] (INPUT is not read)
  fail     prints to stdout and stderr, exits 3
  hang     writes its pid and a child's pid to PIDFILE, then both sleep for ever
  garbage  writes a detector/cloud output with a bad token on line 3
  none     exits 0 without writing OUTPUT
  badindex writes detector indices, the second out of range
  rows     writes 2 descriptor rows (whatever the keypoints)
  width    writes descriptor rows of different widths"""
import os
import subprocess
import sys
import time

mode, out = sys.argv[1], sys.argv[3]
if mode == "fail":
    print("starting the detector")
    print("loading weights", file=sys.stderr)
    print("boom: cannot open weights.pth", file=sys.stderr)
    sys.exit(3)
if mode == "hang":
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(3600)"])
    with open(sys.argv[4] + ".tmp", "w") as f:
        f.write("%d %d\n" % (os.getpid(), child.pid))
    os.rename(sys.argv[4] + ".tmp", sys.argv[4])
    time.sleep(3600)
if mode == "garbage":
    with open(out, "w") as f:
        f.write("0 0 0\n# a comment\n1 two 3\n")
if mode == "badindex":
    with open(out, "w") as f:
        f.write("0 1.5\n99999 0.5\n")
if mode == "rows":
    with open(out, "w") as f:
        f.write("1 2 3\n4 5 6\n")
if mode == "width":
    with open(out, "w") as f:
        f.write("1 2 3\n4 5\n")
