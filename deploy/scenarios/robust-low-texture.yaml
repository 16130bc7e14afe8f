# Robustness (issue 16, thesis §5.3.1): a realistic low-texture membrane. The
# default membrane (albedo spread 0.35, 900 debris particles, 250 wrinkles)
# is easy; a clean InP membrane shows little more than a faint mottle and a
# few particles: spread 0.06, 40 debris, 60 wrinkles, a probe of 30 nm.
name: robust-low-texture
description: "low-texture membrane (albedo spread 0.06, 40 debris), 1000x, medium scan"
seed: 1
sample:
  kind: membrane
  size_um: 600
  texel_um: 0.25
  relief_um: 6
  wrinkle_height_um: 0.6
  wrinkles: 60
  texture_contrast: 0.06
  debris: 40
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
  probe_size_um: 0.03
  electrons_per_pa_us: 10
  detector_noise: 2.0
goal_pose: {x_um: 0, y_um: 0, z_um: 0, rx_deg: 0, ry_deg: 0, rz_deg: 0}
start_offset: {x_um: 5, y_um: 2, z_um: 60, rx_deg: -0.1, ry_deg: 0.2, rz_deg: -1}
