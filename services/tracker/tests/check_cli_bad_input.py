#!/usr/bin/env python3
"""Bad input to `semvs track` gives a message on stderr and a non-zero exit, never a crash."""
import subprocess
import sys

semvs = sys.argv[1]
cases = [
    ["track", "--method", "mutual-information"],
    ["track", "--warp", "perspective"],
    ["track", "--scenario", "no-such-scenario"],
    ["track", "--motion", "/nonexistent/motion.csv"],
    ["track", "--motion-preset", "teleport"],
    ["track", "--roi-size", "4", "--frames", "3", "--depth", "none"],
    ["track", "--images", "/nonexistent-dir"],
]
for args in cases:
    r = subprocess.run([semvs] + args, capture_output=True, text=True, timeout=120)
    assert r.returncode not in (0,) and r.returncode > 0, f"{args}: exit {r.returncode}"
    assert r.stderr.strip(), f"{args}: no message on stderr"
r = subprocess.run([semvs, "track", "--help"], capture_output=True, text=True, timeout=30)
assert r.returncode == 0 and "--method" in r.stdout
print("ok")
