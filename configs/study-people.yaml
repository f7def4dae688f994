# The ci.yaml session with the "people" participant profile (docs/participant-model.md): for
# `blockcopy simulate --config configs/study-people.yaml` and tools/participant_targets.py.
session:
  study: blockcopy-ci
  participant: CI01
  output_dir: recordings
  time_scale: 10
  trials:
    - {name: trial1, seed: 7}

game:
  display: offscreen

roles:
  recorder:
  game:
  optitrack: {backend: simulated, rate_hz: 120}
  eyetracker: {backend: simulated, rate_hz: 75}
  handle: {backend: simulated}
  fusion:
  participant: {profile: people, seed: 3}
