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
print("ok")
