# Robustness (issue 16, thesis §5.2.4 and §5.3.3): the detector's gain and
# offset wander slowly (3 % gain, 2 % of full scale offset, period ~1 min)
# and jump every 20 s of lab time (8 % rms steps of gain and offset), so a
# run of the §5.3.3 start sees several steps mid-run. The raw photometric
# error I - I* sees a step as a large error everywhere; the servo's
# normalised-intensity error (docs/servo.md) and the normalised G
# (docs/supervisor.md) are what let the laws converge through them.
name: robust-brightness
description: "membrane with relief, 1000x, brightness/contrast wander and steps every 20 s"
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
  brightness_wander: true
  wander_gain: 0.03
  wander_offset: 0.02
  wander_period_s: 60
  brightness_steps: true
  step_interval_s: 20
  step_size: 0.08
goal_pose: {x_um: 0, y_um: 0, z_um: 0, rx_deg: 0, ry_deg: 0, rz_deg: 0}
start_offset: {x_um: 10, y_um: 3, z_um: 120, rx_deg: -0.2, ry_deg: 0.5, rz_deg: -3}
