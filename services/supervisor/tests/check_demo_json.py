"""Checks `semvs demo --json` (issue 15): priors named, height map measured by default, no truth for it."""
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
print("demo priors:", json.dumps(p), "uses_truth:", j["uses_truth"])
