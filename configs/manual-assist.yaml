# Manual play with an assisting robot: feel each policy in turn. As configs/manual.yaml (the mouse is
# the tip and the gaze, left button or Space the trigger, R the rotate button), and the robot's tip
# moves up to 80 mm from the mouse towards what the predictor makes of your gaze: a practice trial
# without help, then one trial each of obey, rebel, random and off. Needs a display.
session:
  study: blockcopy-manual-assist
  participant: M00
  time_scale: 1

game:
  display: window

robot:
  assist: {threshold: 0.5, dwell_s: 0.3, reach_mm: 80, speed_mm_s: 400, latency_ms: 30}

design:
  conditions: [obey, rebel, random, off]
  order: listed
  participants: [M00]
  trials_per_condition: 1

roles:
  recorder:
  game:
  optitrack: {backend: mouse, rate_hz: 120}
  eyetracker: {backend: mouse, rate_hz: 75}
  handle: {backend: keyboard}
  fusion:
  predictor: {model: auto}
  assist:
