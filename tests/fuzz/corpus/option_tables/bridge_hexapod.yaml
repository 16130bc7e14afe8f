
host: 127.0.0.1
port: 50000
connect_timeout_s: 2
reply_timeout_s: 0.3
poll_hz: 50
reconnect_interval_s: 0.5
axes: [X, Y, Z, U, V, W]
pivot_axes: [R, S, T]
set_pivot: true
move_velocity: 1
velocity_lead_s: 0.05
halt_timeout_s: 1
enable_servo: true
reference_on_start: false
reference_timeout_s: 120
limits: Table 5.1
