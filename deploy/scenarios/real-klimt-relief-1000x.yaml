# Real texture (issue 22): an image Debian ships as the sample's albedo, so
# the loops run on real texture statistics. Needs the package that ships it
# (deploy/packages.txt); the loader names the file when it is missing.
name: real-klimt-relief-1000x
description: "as real-klimt-1000x with relief: height from the grey levels (0..6 um, smoothed 3 texels), tilt observable with the height map"
seed: 1
sample:
  kind: image
  path: /usr/share/visp-images-data/ViSP-images/Klimt/Klimt.png
  width_um: 250
  height_range_um: 6
  height_smoothing_texels: 3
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
goal_pose: {x_um: 0, y_um: 0, z_um: 0, rx_deg: 0, ry_deg: 0, rz_deg: 0}
start_offset: {x_um: 10, y_um: 3, z_um: 120, rx_deg: -0.2, ry_deg: 0.5, rz_deg: -3}
