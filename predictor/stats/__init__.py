"""Behaviour statistics of recordings: episode durations, fixations, looks and tracking losses.

Parts: :mod:`~predictor.stats.reading` (the streams a trial needs), :mod:`~predictor.stats.fixations`
(I-VT), :mod:`~predictor.stats.looks` (dwells, final looks), :mod:`~predictor.stats.measures`
(measuring and summarising), :mod:`~predictor.stats.output` (table, plots) and
:mod:`~predictor.stats.command` (``blockcopy stats``).

``blockcopy stats RECORDINGS... [--json FILE] [--plots DIR]`` works on any recording with gaze
(``…/fusion/gaze``, :class:`~runtime.messages.ScreenGaze`), objects (``…/game/state``) and
pick/place events (``…/game/events``): live, batch or imported; objects may move (each look is
measured against the object's position in the newest state at or before the gaze sample).
Practice trials (metadata ``practice`` ``true``) are skipped unless asked for.

Definitions (also in ``docs/participant-model.md``, "Measured"):

- **Episodes** are cut as :mod:`predictor.episodes` cuts them: a *pick* episode runs from the trial
  start, the previous place or the previous mismatch to the trigger pull that picks; a *place*
  episode from the pick to the release that places. A mismatch ends its episode without a place
  episode. ``mismatch_rate`` = mismatches / (places + mismatches).
- **Fixations**: I-VT (Salvucci & Goldberg 2000) as Tobii's I-VT filter does it: a 3-sample moving
  median over valid samples, the angular velocity over the two neighbouring samples (visual angle
  at the recorded ``eye_distance_mm``, 650 mm when absent), samples below 30°/s are fixation
  samples; fixations closer than 75 ms and 0.5° are merged, and fixations shorter than 60 ms are
  dropped. A fixation lasts from its first to its last sample plus one sample interval. Invalid
  samples end a fixation.
- **Dwell** on an object: a run of samples whose gaze is within ``LOOK_RADIUS_SIZES`` × the
  object's size of its centre (a square 1.5 object sizes wide); invalid samples neither start nor
  end a dwell; dwells shorter than 60 ms are ignored.
- **Final look before a pick / place**: the time from the start of the last dwell on the picked
  piece / the placed cell that starts within the episode to the trigger pull / release; episodes
  without one (no look at the target) are not counted.
- **First destination look after a pick**: from the pick to the start of the first dwell on the
  cell where that piece is placed (place episodes only).
- **Tracking losses**: runs of invalid samples, lasting from the first invalid sample to the next
  valid one. *Short* losses last less than 500 ms (blinks included), *long* ones at least 500 ms
  (the head out of the tracking box); both per minute of trial time (trial start to trial
  complete). ``valid_gaze_fraction`` is over the same span.
"""

from predictor.stats.command import stats_main
from predictor.stats.fixations import fixations
from predictor.stats.looks import dwells, final_look
from predictor.stats.measures import Measures, measure, measure_trial, summarise
from predictor.stats.reading import TrialData, load_trial_data

__all__ = [
    "Measures",
    "TrialData",
    "dwells",
    "final_look",
    "fixations",
    "load_trial_data",
    "measure",
    "measure_trial",
    "stats_main",
    "summarise",
]
