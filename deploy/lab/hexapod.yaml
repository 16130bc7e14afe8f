# semvs-bridge-hexapod options for the optical rig (docs/bridge-hexapod.md).
rate_hz: 100
gcs:
  host: 127.0.0.1              # the controller's address on the rig's LAN (edit)
  port: 50000
  poll_hz: 50
  axes: [X, Y, Z, U, V, W]
