"""Checks the JSON of `semvs bench faults --smoke` / `semvs bench soak --smoke` (stdin).

faults: one row per fault kind, each measured, the service named, detected
within 4.5 s (the 1.5 s target at CI's 3x slowness) and recovered.
soak: every run converged, every service sampled, no fd / thread growth.
"""
import json
import sys

kind = sys.argv[1]
j = json.load(sys.stdin)
if kind == "faults":
    rows = j["results"]
    assert sorted(r["fault"] for r in rows) == ["hang", "kill", "partition"], rows
    for r in rows:
        for key in ("service", "fault", "mode", "detected_s", "stage_halted_s", "named", "recovered"):
            assert key in r, (key, r)
        assert r["measured"], r
        assert r["named"] and r["recovered"], r
        assert r["detected_s"] is not None and r["detected_s"] <= 4.5, r
        assert r["stage_halted_s"] is None or r["stage_halted_s"] <= 0.75, r
    print("faults smoke:", [(r["service"], r["fault"], r["mode"], r["detected_s"], r["stage_halted_s"]) for r in rows])
elif kind == "soak":
    assert j["runs"] >= 3 and j["failures"] == 0, j
    names = [s["name"] for s in j["services"]]
    assert names == ["stage", "imaging", "dfd", "servo", "supervisor"], names
    for s in j["services"]:
        for key in ("rss_growth_kb_per_run", "fds", "threads", "shm_files"):
            assert key in s, (key, s)
        assert s["fds"]["growth"] <= 0 and s["threads"]["growth"] <= 0, s
    print("soak smoke:", [(s["name"], round(s["rss_growth_kb_per_run"], 1)) for s in j["services"]])
else:
    sys.exit("usage: check_bench_json.py faults|soak")
