# The local deployment: `semvs up` starts these, in this order, as separate
# processes on this host with the loopback profile, and waits for each one to
# report healthy before starting the next. `exec` defaults to semvs-<name>.
# `semvs demo` starts the subset it needs (stage .. supervisor).
profile: semvs_loopback
services:
  - name: stage                 # build/bin/semvs-stage, sim backend (docs/stage.md)
    args: [--set, rate_hz=100]
  - name: imaging               # sim backend, follows the stage (docs/imaging.md)
    args: []
  - name: dfd                   # sharpness, G and its Jacobian per frame (docs/dfd.md)
    args: []
  - name: servo                 # photometric servo, 5 DoF parallel by default (docs/servo.md)
    args: []
  - name: autofocus             # closed-loop WD control (docs/autofocus.md)
    args: []
  - name: calibration           # calibration runs and the latest result (docs/calibration.md)
    args: []
  - name: tracker               # template tracking and pose (docs/tracker.md)
    args: []
  - name: supervisor            # the hybrid 6-DoF pipeline (docs/supervisor.md); step mode unless
                                # args: [--set, mode=continuous] (velocity streaming)
    args: []
  - name: console               # operator console + Foxglove WebSocket gateway (docs/console.md); its start
                                # line (URL with the access token) is the first line of its log
    args: []
