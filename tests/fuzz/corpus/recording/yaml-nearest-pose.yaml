frames:
  - {file: a.pgm, pose: {x_um: 0, y_um: 0, z_um: 0, rx_rad: 0, ry_rad: 0, rz_rad: 0}}
  - {file: b.png, pose: {x_um: 1, y_um: 0, z_um: 0, rx_rad: 0, ry_rad: 0, rz_rad: 0}}
