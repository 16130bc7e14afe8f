pixel_size_um: 0.25
frames:
  - {file: a.pgm, wd_mm: 10, magnification: 1000}
  - {file: b.png, wd_mm: 10.2, pose: {x_um: 1, y_um: 2, z_um: 3, rx_rad: 0, ry_rad: 0, rz_rad: 0.1}}
