"""Checks `semvs demo --json`: priors named, height map measured by default, no truth for it, the
supervisor's optics learned from dfd's model (issue 15); timing_ms split and frame_to_command_ms (issue 14)."""
import json
import sys

j = json.load(open(sys.argv[1]))
p = j["priors"]
for k in ("height_map", "optics", "camera_T_stage"):
    assert "source" in p[k], (k, p[k])
hm = p["height_map"]
assert hm["source"].startswith("measured"), hm
assert not hm["source"].startswith("truth"), hm
assert hm["sweep_frames"] == 41, hm
assert hm["coverage"] >= 0.9, hm
assert "rt/semvs/dfd/depth_map (frame" in hm["servo"], hm
assert "height_map" not in j["uses_truth"], j["uses_truth"]
assert p["camera_T_stage"]["source"] in ("nominal", "calibrated"), p["camera_T_stage"]
opt = p["optics"]
assert opt["source"].startswith("learned: rt/semvs/dfd/model"), opt
assert opt["figure"]["aperture_radius_um"] > 0 and opt["figure"]["depth_of_field_um"] > 0, opt
assert not any(str(t).startswith("optics") for t in j["uses_truth"]), j["uses_truth"]
t = j["timing_ms"]
for k in ("servo", "dfd", "supervisor"):
    assert t["compute"][k] >= 0, t
assert t["compute"]["servo"] > 0 and t["compute"]["dfd"] > 0, t
for k in ("frame_to_servo", "frame_to_supervisor", "servo_output_to_supervisor"):
    assert k in t["transport"], t
for k in ("imaging_scan", "analyses_after_frame"):
    assert k in t["waiting"], t
f2c = t["frame_to_command_ms"]
assert f2c["n"] >= 1 and 0 < f2c["p50"] <= f2c["p99"], f2c
print("demo timing_ms:", json.dumps(t))
print("demo priors:", json.dumps(p), "uses_truth:", j["uses_truth"])
