"""Runs `semvs bench bridge-hexapod --smoke --json` and checks its figures are there and within the issue's bounds."""
import json
import subprocess
import sys

out = subprocess.run([sys.argv[1], "bench", "bridge-hexapod", "--smoke", "--json"], capture_output=True, text=True,
                     timeout=170)
if out.returncode != 0:
    sys.exit(f"bench failed ({out.returncode}):\n{out.stdout}\n{out.stderr}")
j = json.loads(out.stdout)
for key in ("command_to_mov_ms", "stop_to_hlt_ms", "fault_after_loss"):
    assert j[key]["n"] >= 3, (key, j[key])
for key in ("mov_p50_ms", "mov_p99_ms", "stop_p99_ms", "fault_after_loss_ms"):
    assert j[key] > 0, (key, j[key])
assert j["mov_p50_ms"] <= j["mov_p99_ms"], j
assert j["fault_after_loss_ms"] <= 1000, j  # connection loss -> fault within 1 s
assert "load average" in j["uptime"], j["uptime"]
print(json.dumps(j, indent=2))
