# semvs-bridge-camera options for the optical rig (docs/bridges.md, "Camera
# bridge options"). Values outside the camera's own ranges are refused at
# start with the range the camera reports.
camera_id: ""                  # Aravis id ("Basler-21xxxxxx"), serial, or IPv4 address; "": first found
pixel_format: Mono8            # Mono8 → mono8 frames, Mono16 → mono16
exposure_us: 8000
gain_db: 0
frame_rate_hz: 30              # streaming rate
roi: {x: 288, y: 88, width: 1024, height: 1024}   # of the 1600x1200 sensor
streaming: false               # step mode: one exposure per grab
magnification: 2.0             # of the lens
sensor_pixel_um: 5.86          # acA1600-60gm pixel pitch
working_distance_mm: 65
projection: parallel           # telecentric lens
follow_stage: true             # frames carry the hexapod pose nearest their stamp
connect_timeout_s: 20
frame_timeout_ms: 2000
reconnect_period_s: 1.0
