# The thesis's optical rig (§5.2): a GigE Vision camera (Basler acA1600-60gm)
# looking down at a 6-DoF PI hexapod, and the compute services. The two
# bridges serve exactly the topics of the simulated imaging and stage services
# (and report health as "imaging" and "stage"), so everything downstream runs
# unchanged. Bring-up: docs/deploy.md, "Bring up a rig". Edit deploy/lab/*.yaml
# for your camera and controller first; run `semvs up` from the repository
# root (the --config paths are relative to it), on the rig's LAN profile.
#   ./semvs up --deployment deploy/lab-optical.yaml
# One host runs them all here; across hosts use deploy/systemd (one unit per
# service) with the same options.
profile: semvs_lab
services:
  - name: stage                 # PI GCS 2.0 hexapod controller over TCP (docs/bridge-hexapod.md)
    exec: semvs-bridge-hexapod
    args: [--config, deploy/lab/hexapod.yaml]
    start_timeout_s: 60         # referencing (FRF) may run at start
  - name: imaging               # GenICam camera through Aravis (docs/bridges.md)
    exec: semvs-bridge-camera
    args: [--config, deploy/lab/camera.yaml]
    start_timeout_s: 30         # discovery + GenICam XML download
  - name: dfd                   # sharpness, G and its Jacobian per frame (docs/dfd.md)
    args: []
  - name: servo                 # photometric servo (docs/servo.md)
    args: []
  - name: autofocus             # focus by stage z on an optical rig (docs/autofocus.md)
    args: []
  - name: calibration           # calibration runs and the latest result (docs/calibration.md)
    args: []
  - name: tracker               # template tracking and pose (docs/tracker.md)
    args: []
  - name: supervisor            # the hybrid 6-DoF pipeline (docs/supervisor.md)
    args: []
