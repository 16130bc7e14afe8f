name: rig
sample: {kind: chessboard_rig, squares_um: [25, 10, 5], squares_x: 9, squares_y: 7, centre_square_um: 25, dark_albedo: 0.15, light_albedo: 0.85}
column: {magnification: 300, working_distance_mm: 10}
