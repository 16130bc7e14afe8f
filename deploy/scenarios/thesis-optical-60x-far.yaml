# Thesis §5.2: optical digital microscope at 60x on the SmarPod; the object
# scale visibly changes with depth, so the perspective model applies.
# The §5.2.2 validation start: 500 um in x, 1 mm in y (a quarter and half of
# the 1.9 mm field), 2 mm in z, 0.1 deg about x, 2 deg about z. Needs the
# coarse alignment (docs/servo.md).
# Optical-like: large aperture (strong defocus), low noise, no SE contrast.
name: thesis-optical-60x-far
description: "MEMS-like part, optical 60x, perspective, the §5.2.2 far start (500 um, 1 mm, 2 mm, 0.1 deg, 2 deg)"
seed: 3
sample:
  kind: mems
  size_um: 2400
  texel_um: 1.0
  structure_height_um: 20
  finger_width_um: 30
  finger_gap_um: 30
  finger_length_um: 300
  seed: 11
column:
  magnification: 60
  working_distance_mm: 30.0
  dwell_time_us: 1.0
  probe_current_pa: 100
  frame_averaging: 1
  width: 512
  height: 512
  projection: perspective
physics:
  nominal_wd_mm: 30.0
  aperture_radius_um: 1100
  electrons_per_pa_us: 1000
  detector_noise: 1.0
  edge_tilt_contrast: false
goal_pose: {x_um: 0, y_um: 0, z_um: 0, rx_deg: 0, ry_deg: 0, rz_deg: 0}
start_offset: {x_um: 500, y_um: 1000, z_um: 2000, rx_deg: 0.1, ry_deg: 0, rz_deg: 2}
