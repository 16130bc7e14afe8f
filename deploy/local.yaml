# The local deployment: `semvs up` starts these, in this order, as separate
# processes on this host with the loopback profile, and waits for each one to
# report healthy before starting the next. `exec` defaults to semvs-<name>.
profile: semvs_loopback
services:
  - name: stage                 # build/bin/semvs-stage, sim backend (docs/stage.md)
    args: [--set, rate_hz=100]
