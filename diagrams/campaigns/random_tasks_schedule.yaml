# random_tasks with contact schedules (issue 9): trial i draws the same task, object,
# friction and team size as random_tasks' trial i, and plans the fewest segments whose
# plan is trackable (fixed contacts when those already are).
#
# Random tasks (issue 7): does the method work on paths and objects it was not tuned on?
#
# Trial i draws, from numpy's default_rng([seed, i]):
# - a path from the origin in a uniformly random direction, one of (evenly)
#   straight | arc (left or right) | s_curve (left-right or right-left) | bspline (3-4
#   pieces of random curvature of either sign); length 0.6-1.6 m, radius of curvature
#   >= 0.4 m, total heading change <= 2 rad; mean speed 0.02-0.06 m/s (constant along
#   the path), so durations of 10-80 s;
# - an ellipse with semi-axes a >= b, both in 0.15-0.30 m, mass 0.2-0.6 kg, inertia of a
#   uniform lamina m (a^2 + b^2) / 4;
# - mu_f 0.3-0.8 (object-floor), mu 0.15-0.4 (robot-object), 2, 3 or 4 robots.
# The plant, the controller and the optimiser settings are the base scenario's (one set
# of gains for every task); truth = nominal. The orientation is held at 0.
name: random_tasks_schedule
description: >
  random_tasks planning contact schedules (optimizer.segments 0: the fewest trackable
  segments): the same trials (same seed) as random_tasks.
base_scenario: paper_bspline_3_schedule
trials: 100
seed: 7
generator:
  enabled: true
  path_kinds: [bspline, arc, s_curve, straight]
  path_length: {low: 0.6, high: 1.6}     # m
  mean_speed: {low: 0.02, high: 0.06}    # m/s
  min_turn_radius: 0.4                   # m
  max_turn: 2.0                          # rad
  semi_axes: {low: 0.15, high: 0.30}     # m
  mass: {low: 0.2, high: 0.6}            # kg
  object_floor: {low: 0.3, high: 0.8}
  robot_object: {low: 0.15, high: 0.4}
  robots: [2, 3, 4]
