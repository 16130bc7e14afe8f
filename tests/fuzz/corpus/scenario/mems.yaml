sample: {kind: mems, size_um: 100, texel_um: 0.5, structure_height_um: 2, finger_width_um: 3, finger_gap_um: 2, finger_length_um: 30, seed: 3}
column: {magnification: 500, working_distance_mm: 8, projection: perspective}
