# Simulated participants as hard to read as real people (issue 15): the default population plus
# what real gaze shows and it lacked (docs/participant-model.md, "What real gaze adds"). Values
# marked "fitted" have no published figure: their means were fitted (by hand, four rounds of
# `tools/participant_targets.py --quick --trait ...`) to the paper's low-chance accuracies; the
# table they give: `.venv/bin/python tools/participant_targets.py` (docs/participant-model.md).
extends: default

gaze:
  # The final looks, measured to the trigger (the default's 0.57 s and 1.15 s). Land, Mennie &
  # Rusted 1999: the eyes reach the object about 0.6 s before the hand does, and the trigger comes
  # arrive_lead (0.15-0.4 s) after the hand: about 0.85 s before the trigger. The place look has no
  # published value: fitted (paper's place accuracy at 1.5 and 3 s).
  pick_look_median_s: {mean: 0.75, sd: 0.08, min: 0.55, max: 0.95}
  place_look_median_s: {mean: 1.9, sd: 0.15, min: 1.5, max: 2.3}
  # The eyes move on before the hand has finished: gaze leaves a grasp site around when the grasp
  # is secured (Johansson et al. 2001) and goes to where the object will go (Ballard et al. 1995;
  # Land, Mennie & Rusted 1999). On GAIPAT the nearest block at the grasp is the grasped one in 60 %
  # of picks (blockcopy evaluate, nearest at t_prior 0). Share and lead: fitted.
  p_leave_before_pick: {mean: 0.68, sd: 0.1, min: 0.4, max: 0.9}
  leave_before_pick_median_s: {mean: 0.3, sd: 0.06, min: 0.15, max: 0.5}
  # The paper's "close competitor" errors: a last glance at the nearest rival inside the final
  # look. Rate: fitted.
  p_late_revisit: {mean: 0.35, sd: 0.08, min: 0.15, max: 0.55}
  # Search fixations on things no longer needed (built cells, unneeded pieces): visual search in
  # natural tasks lands on task-irrelevant objects too (Hayhoe & Ballard 2005). Rate: fitted.
  search_fixations_mean: {mean: 1.5, sd: 0.4, min: 0.5, max: 2.5}
  # Primary saccades fall about 10 % short and are corrected after 100-150 ms (Becker 1989);
  # the share of saccades that need it grows with amplitude: assumed one in three.
  p_undershoot: {mean: 0.3, sd: 0.08, min: 0.1, max: 0.5}
  # Places with rival cells that show a trending choice (the default's 0.5: no published rate;
  # fitted, the paper's place accuracy at 3 s).
  p_trending: {mean: 0.7, sd: 0.1, min: 0.45, max: 0.9}
  # Some places are decided late, after scanning the matching cells (the paper's "trending
  # choice" taken further). Rate: fitted.
  p_late_choice: {mean: 0.05, sd: 0.02, min: 0.0, max: 0.1}

eye_tracker:
  # Accuracy degrades towards the edges of the tracked area (Holmqvist et al. 2011: typically
  # 0.5 deg worse at the corners) and with time since calibration (drift, same source).
  offset_gradient_deg: {mean: 0.5, sd: 0.15, min: 0.2, max: 0.9}
  drift_deg_per_min: {mean: 0.2, sd: 0.05, min: 0.1, max: 0.35}
  # A tracker on the robot loses the eyes while the robot swings: the fastest part of a reach
  # (minimum-jerk peak speed 1.9 x mean). Threshold: fitted.
  reach_loss_speed_mm_s: {mean: 700, sd: 150, min: 400, max: 1000}
