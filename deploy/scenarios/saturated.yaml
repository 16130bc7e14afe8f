# Negative scene: brightness/contrast far too high, every pixel clips at 255.
name: saturated
description: "saturated image (negative tests)"
seed: 6
sample:
  kind: membrane
  size_um: 600
  seed: 7
column: {magnification: 1000, working_distance_mm: 10.0, dwell_time_us: 3.3, probe_current_pa: 100, width: 512, height: 512}
physics: {brightness: 0.9, contrast: 3.0}
goal_pose: {x_um: 0, y_um: 0, z_um: 0}
start_offset: {x_um: 10, y_um: 3, z_um: 120}
