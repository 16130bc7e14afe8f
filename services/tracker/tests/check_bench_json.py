#!/usr/bin/env python3
"""`semvs bench track --smoke --json` parses and carries the keys of issue #9."""
import json
import subprocess
import sys

out = subprocess.run([sys.argv[1], "bench", "track", "--smoke", "--json"], check=True,
                     capture_output=True, text=True, timeout=280).stdout
doc = json.loads(out)
for key in ("methods", "visp", "rmse"):
    assert key in doc, f"missing {key}"
names = [m["name"] for m in doc["methods"]]
assert names == ["ssd", "zncc", "defocus"], names
for m in doc["methods"] + doc["visp"]:
    for k in ("name", "ms_per_frame_128", "ms_per_frame_256", "frames_tracked", "frames_total"):
        assert k in m, f"{m.get('name')}: missing {k}"
    assert m["frames_total"] > 0 and 0 <= m["frames_tracked"] <= m["frames_total"]
for m in doc["methods"]:
    assert m["ms_per_frame_128"] > 0 and m["ms_per_frame_256"] > 0
if doc["visp_available"]:
    assert [v["name"] for v in doc["visp"]] == ["vpTemplateTrackerSSDInverseCompositional",
                                                "vpTemplateTrackerZNCCInverseCompositional"]
for k in ("x_um", "y_um", "rz_deg", "z_um_sigma", "z_um_gradient", "z_um_particle_filter"):
    assert k in doc["rmse"], f"rmse: missing {k}"
# Issue 16: on the changing-blur sequence (fast scan, plain trackers) the
# defocus-aware tracker holds every frame while SSD and ZNCC each lose one.
blur = {m["name"]: m for m in doc["blur_sequence"]["methods"]}
assert blur["defocus"]["frames_tracked"] == blur["defocus"]["frames_total"], blur["defocus"]
for name in ("ssd", "zncc"):
    assert blur[name]["frames_tracked"] < blur[name]["frames_total"], blur[name]
print("ok")
