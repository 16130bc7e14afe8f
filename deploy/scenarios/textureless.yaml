# Negative scene: a flat, uniform surface (no texture, no relief). Algorithms
# must refuse (no gradient, no sharpness peak) rather than report garbage.
name: textureless
description: "texture-less flat surface (negative tests)"
seed: 5
sample: {kind: uniform, size_um: 2000, albedo: 0.5}
column: {magnification: 1000, working_distance_mm: 10.0, dwell_time_us: 3.3, probe_current_pa: 100, width: 512, height: 512}
goal_pose: {x_um: 0, y_um: 0, z_um: 0}
start_offset: {x_um: 10, y_um: 3, z_um: 120}
