# The follow-up study (docs/assistance.md): every participant plays every assistance policy, in the
# order of their row of a balanced Latin square. Run one participant's session with
#   blockcopy run configs/study-assist.yaml --set session.participant=P03
# Simulated devices here; for a lab, take the device sections of your hardware config.
session:
  study: blockcopy-assist
  participant: P01
  time_scale: 1

game:
  display: auto

robot:
  assist: {threshold: 0.5, dwell_s: 0.2, reach_mm: 80, speed_mm_s: 400, latency_ms: 30}

design:
  conditions: [off, obey, rebel, random]
  order: latin_square
  participants: [P01, P02, P03, P04, P05, P06, P07, P08]
  trials_per_condition: 2
  practice: true

roles:
  recorder:
  game:
  optitrack: {backend: simulated, rate_hz: 120}
  eyetracker: {backend: simulated, rate_hz: 75}
  handle: {backend: simulated}
  fusion:
  participant: {profile: default, seed: 3}
  predictor: {model: auto}
  assist:
