# One full simulated trial with the robot acting on the prediction (CI runs it with obey and rebel).
# The tip moves up to 80 mm from where the hand holds it, at up to 400 mm/s, 30 ms after a command.
session:
  study: blockcopy-ci
  participant: CI03
  output_dir: recordings
  time_scale: 10
  trials:
    - {name: trial1, seed: 8}

game:
  display: offscreen

robot:
  assist: {policy: obey, threshold: 0.5, dwell_s: 0.2, reach_mm: 80, speed_mm_s: 400, latency_ms: 30}

roles:
  recorder:
  game:
  optitrack: {backend: simulated, rate_hz: 120}
  eyetracker: {backend: simulated, rate_hz: 75}
  handle: {backend: simulated}
  fusion:
  participant: {profile: default, seed: 5}
  predictor: {model: auto}
  assist:
