# Thesis §5.3.3, first 6-DoF experiment: membrane sample (Fig. 5.10b) at
# 1000x, medium scan speed (3.3 us/pixel), start 10 um, 3 um, 120 um,
# -0.2 deg, 0.5 deg, -3 deg from the goal. At the goal the surface is in
# focus (WD 10 mm = nominal); the start is 120 um out of focus (sigma ~2.4 px).
name: thesis-sem-1000x-planar
description: "as thesis-sem-1000x but a planar membrane (no relief): tilt is unobservable"
seed: 1
sample:
  kind: membrane
  size_um: 600
  texel_um: 0.25
  relief_um: 0
  wrinkle_height_um: 0
  seed: 7
column:
  magnification: 1000
  working_distance_mm: 10.0
  dwell_time_us: 3.3
  probe_current_pa: 100
  frame_averaging: 1
  width: 512
  height: 512
  projection: parallel
physics:
  nominal_wd_mm: 10.0
  aperture_radius_um: 90
  electrons_per_pa_us: 10
  detector_noise: 2.0
goal_pose: {x_um: 0, y_um: 0, z_um: 0, rx_deg: 0, ry_deg: 0, rz_deg: 0}
start_offset: {x_um: 10, y_um: 3, z_um: 120, rx_deg: -0.2, ry_deg: 0.5, rz_deg: -3}
