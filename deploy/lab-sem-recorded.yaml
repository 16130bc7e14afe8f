# Recorded SEM data instead of a live column: semvs-imaging --backend files
# replays a directory of real images with its sidecar (docs/imaging.md,
# "Backend files"), so dfd, autofocus (a recorded focus series), the tracker
# (a recorded sequence) and calibration run on recordings. The simulated
# stage stands in for the stage the recording was taken with: with
# files.order nearest_pose its pose picks the recorded frame, with nearest_wd
# the column's working distance does (what autofocus changes).
# The example recording is ViSP's Klimt focus series (visp-images-data);
# point --files at your own directory. Run from the repository root:
#   ./semvs up --deployment deploy/lab-sem-recorded.yaml
profile: semvs_loopback
services:
  - name: stage                 # simulated stage (docs/stage.md)
    args: [--set, rate_hz=100]
  - name: imaging               # recorded images (docs/imaging.md, backend files)
    args: [--backend, files, --files, deploy/recordings/klimt-focus, --set, files.order=nearest_wd]
  - name: dfd
    args: []
  - name: autofocus
    args: []
  - name: calibration
    args: []
  - name: tracker
    args: []
