# Robustness (issue 16): thermal drift of the image at 1000x. A real SEM
# drifts a few nm/s after the chamber has settled (and far more right after
# pumping); here 5 nm/s in x and -3 nm/s in y (0.30 and -0.18 um/min) plus a
# slow random walk of 50 nm rms (period ~2 min). The desired image is taught
# at t = 0; a run of ~100 s of lab time sees the image move by ~0.5 um (4 px).
# The goal that matters is the beam-relative one: the stage pose at which the
# image equals the taught view moves with the drift (docs/supervisor.md).
name: robust-drift
description: "membrane with relief, 1000x, image drift 0.3 um/min + random walk, small start offset"
seed: 1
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
  drift: true
  drift_rate_x_um_per_s: 0.005
  drift_rate_y_um_per_s: -0.003
  drift_walk_um: 0.05
goal_pose: {x_um: 0, y_um: 0, z_um: 0, rx_deg: 0, ry_deg: 0, rz_deg: 0}
start_offset: {x_um: 10, y_um: 3, z_um: 120, rx_deg: -0.2, ry_deg: 0.5, rz_deg: -3}
