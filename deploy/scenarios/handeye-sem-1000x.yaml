# thesis-sem-1000x (membrane with relief, 1000x, §5.3.3 start offset) with a
# camera-to-stage error the services do not know: the scan is rotated 2.5 deg
# about the stage's z axis and the beam is tilted 0.6 / -0.4 deg against the
# stage's z axis (truth cM_F = Default(W0) * error), and the true pixel size is
# 3 % smaller than the magnification setting says (k 3 % above 0.00897).
# Hand-eye calibration (semvs hand-eye) must recover the rotation within 0.1 deg.
name: handeye-sem-1000x
description: "membrane with relief, 1000x, camera_T_stage error rz 2.5 deg, tilt 0.6/-0.4 deg, scale +3 %"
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
  k_px_per_um_per_x_at_1024: 0.0092391
goal_pose: {x_um: 0, y_um: 0, z_um: 0, rx_deg: 0, ry_deg: 0, rz_deg: 0}
start_offset: {x_um: 10, y_um: 3, z_um: 120, rx_deg: -0.2, ry_deg: 0.5, rz_deg: -3}
camera_T_stage_error: {rx_deg: 0.6, ry_deg: -0.4, rz_deg: 2.5}
