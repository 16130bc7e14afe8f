# Multi-scale chessboard calibration rig (thesis Fig. 2.5): fields of 9 x 7
# squares (8 x 6 inner corners) with squares of 25, 10, 5, 2, 1 um, side by
# side along x. `centre_square_um` is the field at the plate origin (5 um:
# fits the 114 um field of view at 1000x / 512 px). For other magnifications
# move the stage to another field (Sample::rig_fields() gives the centres).
# Calibration poses in the thesis: rotation about z 0-40 deg, tilt 0-8 deg.
name: calibration-rig
description: "multi-scale chessboard rig, 1000x, medium scan"
seed: 4
sample:
  kind: chessboard_rig
  squares_um: [25, 10, 5, 2, 1]
  squares_x: 9
  squares_y: 7
  centre_square_um: 5
column:
  magnification: 1000
  working_distance_mm: 10.0
  dwell_time_us: 3.3
  probe_current_pa: 100
  width: 512
  height: 512
  projection: parallel
goal_pose: {x_um: 0, y_um: 0, z_um: 0, rx_deg: 0, ry_deg: 0, rz_deg: 0}
start_offset: {x_um: 0, y_um: 0, z_um: 0, rx_deg: 0, ry_deg: 0, rz_deg: 0}
