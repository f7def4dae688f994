# A session whose devices replay a recorded trial, spelled out. `blockcopy replay FILE.mcap` builds
# this from the recording itself (its config, trial and seed); use this file to replay with other
# settings. Set the recording once below (the three roles share it through the YAML anchor), the
# trial to its recorded name and seed (the recording's blockcopy.session metadata: trial_name, seed)
# and duration_s to its length. With --set, each role's file must be set:
#   blockcopy run configs/replay.yaml --set roles.optitrack.replay.file=F \
#     --set roles.eyetracker.replay.file=F --set roles.handle.replay.file=F
session:
  study: blockcopy-replay
  participant: CI01
  time_scale: 10
  duration_s: 240        # the recording's length: the replayed trial ends with its samples
  trials:
    - {name: trial1, seed: 7}

game:
  display: offscreen

roles:
  recorder:
  game:
  optitrack: {backend: replay, replay: &recording {file: recordings/CI01/SESSION/00-trial1.mcap}}
  eyetracker: {backend: replay, replay: *recording}
  handle: {backend: replay, replay: *recording}
  fusion:
