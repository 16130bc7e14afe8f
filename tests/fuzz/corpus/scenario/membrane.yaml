name: fuzz-membrane
description: "small membrane"
seed: 1
sample: {kind: membrane, size_um: 60, texel_um: 0.25, relief_um: 6, wrinkle_height_um: 1.2, wrinkles: 20, debris: 30, seed: 7}
column: {magnification: 1000, working_distance_mm: 10.0, dwell_time_us: 3.3, probe_current_pa: 100, frame_averaging: 1, width: 128, height: 96, projection: parallel}
physics: {nominal_wd_mm: 10.0, aperture_radius_um: 90, electrons_per_pa_us: 10, detector_noise: 2.0, drift: true, drift_rate_x_um_per_s: 0.1}
goal_pose: {x_um: 0, y_um: 0, z_um: 0, rx_deg: 0, ry_deg: 0, rz_deg: 0}
start_offset: {x_um: 10, y_um: 3, z_um: 120, rx_deg: -0.2, ry_deg: 0.5, rz_deg: -3}
camera_T_stage_error: {rx_deg: 0.1, rz_deg: 0.2}
pivot_um: [0, 0, 500]
