sim:
  travel: {x_um: [-6000, 6000], z_um: [-3000, 3000]}
  max_linear_speed_um_s: 2000
  time_mode: realtime
  initial_pose: [0, 0, 0, 0, 0, 0]
