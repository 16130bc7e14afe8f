# Thesis §5.3.3, second experiment: "the noise level is superior to the
# previous experiments and the contrast is inferior". Faster scan, lower
# probe current, lower contrast, some line correlation; start 10 um, 5 um,
# 150 um, -1 deg, 2 deg, -5 deg from the goal.
name: thesis-sem-noisy
description: "membrane, 1000x, noisier and lower contrast, §5.3.3 experiment 2 start offset"
seed: 2
sample:
  kind: membrane
  size_um: 600
  texel_um: 0.25
  relief_um: 6
  wrinkle_height_um: 1.2
  seed: 7
column:
  magnification: 1000
  working_distance_mm: 10.0
  dwell_time_us: 1.0
  probe_current_pa: 50
  frame_averaging: 1
  width: 512
  height: 512
  projection: parallel
physics:
  nominal_wd_mm: 10.0
  aperture_radius_um: 90
  electrons_per_pa_us: 10
  detector_noise: 4.0
  line_correlation: 0.3
  brightness: 0.15
  contrast: 0.6
goal_pose: {x_um: 0, y_um: 0, z_um: 0, rx_deg: 0, ry_deg: 0, rz_deg: 0}
start_offset: {x_um: 10, y_um: 5, z_um: 150, rx_deg: -1, ry_deg: 2, rz_deg: -5}
