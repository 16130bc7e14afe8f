#!/usr/bin/env python3
"""Runs `semvs bench servo --smoke --json` and checks the keys the issue asks for."""
import json
import subprocess
import sys

out = subprocess.run([sys.argv[1], "bench", "servo", "--smoke", "--json"], capture_output=True, text=True, timeout=600)
if out.returncode != 0:
    sys.exit(f"bench servo exited {out.returncode}: {out.stderr}")
j = json.loads(out.stdout)
for key in ("iteration_ms", "visp_iteration_ms", "image_size", "success_rate"):
    if key not in j:
        sys.exit(f"missing key {key}")
if not (isinstance(j["iteration_ms"], (int, float)) and j["iteration_ms"] > 0):
    sys.exit("iteration_ms must be a positive number")
if j["visp_iteration_ms"] is not None and not j["visp_iteration_ms"] > 0:
    sys.exit("visp_iteration_ms must be positive or null")
if len(j["image_size"]) != 2:
    sys.exit("image_size must be [width, height]")
for k in ("coarse", "plain"):
    v = j["success_rate"][k]
    if not 0.0 <= v <= 1.0:
        sys.exit(f"success_rate.{k} out of [0, 1]: {v}")
fd = j.get("jacobian_fd_agreement")
if not isinstance(fd, dict):
    sys.exit("missing jacobian_fd_agreement")
for model, dofs in (("parallel", ("x", "y", "rx", "ry", "rz")), ("perspective", ("x", "y", "z", "rx", "ry", "rz"))):
    for d in dofs:
        v = fd.get(model, {}).get(d)
        if not isinstance(v, (int, float)) or not v <= 1.0:
            sys.exit(f"jacobian_fd_agreement.{model}.{d} must be a number <= 1: {v}")
print("ok", json.dumps({k: j[k] for k in ("iteration_ms", "visp_iteration_ms", "image_size", "success_rate")}))
