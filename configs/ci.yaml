# One full simulated trial at a high time scale, offscreen: what CI and the integration test run.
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
  participant: {profile: default, seed: 3}
