# Robustness (issue 16, thesis §6.4.3): changing the working distance (a
# refocus) rotates and scales a real SEM image slightly: here 0.1 deg and
# 0.4 % per mm (sim.h). The loop is told the focus was changed after the
# teach (SimPositionOptions::wd_change_mm); with the taught WD restored before
# servoing (the default) the effect vanishes, left changed the servo absorbs
# it into theta_z (docs/supervisor.md gives both figures). The probe has a
# finite size too (30 nm sigma, ~0.13 px at 1000x on 512 px).
name: robust-wd-probe
description: "membrane with relief, 1000x, WD rotation/scale on a focus change, probe 30 nm"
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
  probe_size_um: 0.03
  electrons_per_pa_us: 10
  detector_noise: 2.0
  wd_rotation_scale: true
  wd_rotation_rad_per_mm: 0.0017
  wd_scale_per_mm: 0.004
goal_pose: {x_um: 0, y_um: 0, z_um: 0, rx_deg: 0, ry_deg: 0, rz_deg: 0}
start_offset: {x_um: 10, y_um: 3, z_um: 120, rx_deg: -0.2, ry_deg: 0.5, rz_deg: -3}
