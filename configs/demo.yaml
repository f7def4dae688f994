# A whole simulated participant session: a practice trial and three data trials, as in the paper,
# run 5x faster than real time so it ends in about two minutes, with live intent prediction shown
# in the game (the robot's view) and in the status table. `make run` runs this. The first run
# trains the predictor's model on a simulated study and caches it (`model: auto`).
session:
  study: blockcopy-demo
  participant: P01
  output_dir: recordings
  time_scale: 5
  trials:
    - {name: practice, seed: 11, practice: true}
    - {name: trial1, seed: 12}
    - {name: trial2, seed: 13}
    - {name: trial3, seed: 14}

game:
  display: auto          # a window when a display exists, offscreen otherwise
  show_prediction: true   # highlight the predicted target, as the robot would point at it

roles:
  recorder:
  game:
  optitrack: {backend: simulated, rate_hz: 120}
  eyetracker: {backend: simulated, rate_hz: 75}
  handle: {backend: simulated}
  fusion:
  participant: {profile: default, seed: 1}
  predictor: {model: auto}
  # The live view: open Foxglove, Open connection, Foxglove WebSocket, the URL printed at the start
  # (ws://127.0.0.1:8765; another free port if that one is taken). Layout: docs/foxglove/.
  viewer: {port: 8765}
