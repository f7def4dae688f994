# Manual play, no hardware: the game window's mouse is both the robot's tip and the gaze, and its
# buttons and keys are the handle (left button or Space: trigger; R or right button: rotate;
# Escape or closing the window: quit). Needs a display. See docs/devices-manual-replay.md.
session:
  study: blockcopy-manual
  participant: M00
  time_scale: 1
  trials:
    - {name: practice, seed: 1, practice: true}
    - {name: trial1, seed: 2}

game:
  display: window

roles:
  recorder:
  game:
  optitrack: {backend: mouse, rate_hz: 120}
  eyetracker: {backend: mouse, rate_hz: 75}
  handle: {backend: keyboard}
  fusion:
