# One full simulated trial with the live predictor and the predicted target highlighted (CI).
session:
  study: blockcopy-ci
  participant: CI02
  output_dir: recordings
  time_scale: 10
  trials:
    - {name: trial1, seed: 8}

game:
  display: offscreen
  show_prediction: true

roles:
  recorder:
  game:
  optitrack: {backend: simulated, rate_hz: 120}
  eyetracker: {backend: simulated, rate_hz: 75}
  handle: {backend: simulated}
  fusion:
  participant: {profile: default, seed: 5}
  predictor: {model: auto}
