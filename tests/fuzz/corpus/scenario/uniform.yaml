name: fuzz-uniform
seed: 5
sample: {kind: uniform, size_um: 200, albedo: 0.5}
column: {magnification: 1000, working_distance_mm: 10.0, dwell_time_us: 3.3, probe_current_pa: 100, width: 64, height: 48}
goal_pose: {x_um: 0, y_um: 0, z_um: 0}
start_offset: {x_um: 10, y_um: 3, z_um: 120}
