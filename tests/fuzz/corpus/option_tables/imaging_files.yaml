dir: ""
sidecar: ""
order: sequence
loop: true
pixel_size_um: 1
magnification: 1000
working_distance_mm: 10
rotation_weight_um_per_rad: 1000
max_frames: 5000
