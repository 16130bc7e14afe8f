bind: 127.0.0.1
port: 8765
token: ""
view_without_token: false
max_clients: 16
max_message_bytes: 65536
reports_dir: semvs-reports
preview:
  max_width_px: 512
  format: jpeg
  jpeg_quality: 80
frame_queue_bytes: 262144
small_queue_bytes: 65536
health_period_ms: 500
call_timeout_s: 10
run_timeout_s: 1800
device_id: 0
