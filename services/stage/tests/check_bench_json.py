"""Runs `semvs bench stage --smoke --json` and checks the figures are there and sane."""
import json
import subprocess
import sys

out = subprocess.run([sys.argv[1], "bench", "stage", "--smoke", "--json"], capture_output=True, text=True,
                     timeout=170)
if out.returncode != 0:
    sys.exit(f"bench failed ({out.returncode}):\n{out.stdout}\n{out.stderr}")
j = json.loads(out.stdout)
core, service = j["core"], j["service"]
for key in ("advance_cruise_ns_per_1ms_step", "advance_line_ns_per_1ms_step", "validate_move_ns",
            "validate_velocity_ns", "plan_line_ns"):
    assert core[key] > 0, key
d = core["move_duration_s"]
assert abs(d["full_x_travel_12mm"] - 6.1) < 1e-9, d  # 0.1 s ramps + 5.8 s cruise at 2 mm/s
assert d["step_1um"] < d["thesis_5_2_2_start_offset"] < d["full_x_travel_12mm"], d
for key in ("command_round_trip_ms", "stop_topic_to_rest_ms", "commander_killed_to_rest_ms_timeout_0_3s",
            "commander_killed_to_rest_ms_timeout_5s"):
    assert service[key]["n"] >= 1, (key, service[key])
# The 5 s timeout can only be beaten by the liveliness watch.
assert service["commander_killed_to_rest_ms_timeout_5s"]["max"] < 4500, service
assert service["stage_exit_code"] == 0, service
print(json.dumps(j, indent=2))
