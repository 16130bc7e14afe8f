rate_hz: 100
device_id: 0
backend: sim
watchdog_grace_s: 0.05
sim: ~
