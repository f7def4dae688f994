# The default population of simulated participants (sources: docs/participant-model.md).
# Each trait is a number (everyone the same) or {mean, sd, min, max}: a normal distribution over
# people, clipped. Each simulated person draws their own value once; their episodes then vary
# around it. Units are in the names: _s seconds, _ms milliseconds, _mm millimetres, p_ probability.

episodes:
  # Stolzenwald & Mayol-Cuevas (paper, Results): pick 3.61 s (SD 1.36), place 4.65 s (SD 1.34),
  # pooled over 16 people. Between-person SD 0.45 s; within-person SD chosen so that
  # sqrt(between^2 + within^2) gives the pooled SD.
  pick_mean_s: {mean: 3.61, sd: 0.45, min: 3.0, max: 4.6}
  pick_sd_s: {mean: 1.27, sd: 0.12, min: 0.9, max: 1.6}
  pick_min_s: 2.2            # 1.3 s gripper + reach + shortest final look
  place_mean_s: {mean: 4.58, sd: 0.45, min: 3.85, max: 5.55}
  place_sd_s: {mean: 1.25, sd: 0.12, min: 0.9, max: 1.6}
  place_min_s: 2.7           # 1.3 s gripper + rotations + reach
  retry_mean_s: 1.2
  gripper_s: 1.3             # paper, Data Collection

gaze:
  # Fixations in visual tasks: median about 250 ms, right-skewed (Rayner 1998; Henderson 2003).
  fixation_median_ms: {mean: 250, sd: 20, min: 200, max: 300}
  fixation_sigma: {mean: 0.4, sd: 0.05, min: 0.3, max: 0.5}
  fixation_min_ms: 80
  # Main sequence, D = 21 ms + 2.2 ms/deg (Carpenter 1988; Bahill, Clark & Stark 1975).
  saccade_intercept_ms: {mean: 21, sd: 1.5, min: 17, max: 25}
  saccade_slope_ms_per_deg: {mean: 2.2, sd: 0.15, min: 1.8, max: 2.6}
  fixation_jitter: 0.1
  # Eye before hand: ~0.6 s before a pick (Land et al. 1999), ~1.25 s before a place (assumed,
  # from the paper's 1.5 s anticipation of placing).
  pick_look_median_s: {mean: 0.57, sd: 0.06, min: 0.42, max: 0.72}
  pick_look_sigma: 0.45
  pick_look_min_s: 0.2
  pick_look_max_s: 1.5
  place_look_median_s: {mean: 1.15, sd: 0.08, min: 0.95, max: 1.35}
  place_look_sigma: 0.3
  place_look_min_s: 0.5
  place_look_max_s: 2.5
  after_pick_mean_s: {mean: 0.63, sd: 0.05, min: 0.52, max: 0.75}
  after_pick_sd_s: 0.08
  after_place_mean_s: {mean: 0.45, sd: 0.08, min: 0.25, max: 0.7}
  after_place_sd_s: 0.12
  # Planning the whole work cycle (paper, Discussion; Ballard et al. 1995).
  p_planning: {mean: 0.28, sd: 0.06, min: 0.12, max: 0.45}
  p_early_target: 0.5
  competitor_min: 1
  competitor_max: 3
  p_no_look: {mean: 0.075, sd: 0.012, min: 0.05, max: 0.1}
  p_trending: {mean: 0.5, sd: 0.1, min: 0.25, max: 0.75}

hand:
  # Fitts' law reach, MT = a + b log2(D/W + 1) (Fitts 1954), minimum-jerk path (Flash & Hogan 1985).
  reach_base_s: {mean: 0.3, sd: 0.04, min: 0.2, max: 0.4}
  reach_s_per_bit: {mean: 0.12, sd: 0.02, min: 0.08, max: 0.16}
  reach_min_s: 0.3
  arrive_lead_min_s: 0.15
  arrive_lead_max_s: 0.4
  aim_sd_mm: {mean: 5, sd: 1, min: 3, max: 8}
  hover_z_mm: {mean: 25, sd: 8, min: 10, max: 60}
  hand_reaction_s: {mean: 0.2, sd: 0.03, min: 0.12, max: 0.3}
  rotate_first_s: {mean: 0.25, sd: 0.04, min: 0.18, max: 0.35}
  rotate_interval_min_s: 0.3
  rotate_interval_max_s: 0.5

errors:
  p_wrong_orientation: {mean: 0.03, sd: 0.01, min: 0.0, max: 0.06}
  p_extra_rotation: {mean: 0.06, sd: 0.02, min: 0.0, max: 0.12}

eye_tracker:
  # Remote-tracker data quality (Holmqvist et al. 2011): ~0.5-1 deg accuracy, ~0.3 deg precision.
  offset_deg: {mean: 0.7, sd: 0.12, min: 0.4, max: 1.0}
  noise_deg_rms: {mean: 0.3, sd: 0.04, min: 0.2, max: 0.4}
  # Spontaneous blinks 10-15/min, 100-300 ms (Bentivoglio et al. 1997; Caffier et al. 2003).
  blink_per_min: {mean: 12.5, sd: 1.2, min: 10, max: 15}
  blink_min_ms: 100
  blink_max_ms: 300
  # Short losses and the head leaving the tracking box (paper, Results): assumed rates.
  loss_per_min: {mean: 40, sd: 4, min: 32, max: 48}
  loss_median_ms: 85
  loss_min_ms: 60
  loss_max_ms: 500
  long_loss_every_min_s: 30
  long_loss_every_max_s: 60
  long_loss_median_s: 0.7
