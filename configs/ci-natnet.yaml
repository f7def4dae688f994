# configs/ci.yaml with the simulated OptiTrack sent through real NatNet UDP (our server → our client
# on 127.0.0.1), so the whole NatNet path runs in CI without Motive.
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
  optitrack: {backend: simulated, rate_hz: 120, transport: natnet}
  eyetracker: {backend: simulated, rate_hz: 75}
  handle: {backend: simulated}
  fusion:
  participant: {profile: default, seed: 3}
