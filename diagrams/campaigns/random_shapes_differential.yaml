# random_shapes pushed by e-puck differential-drive robots: random_tasks' paths, friction
# and teams, with the object's outline drawn too (generator.shapes, evenly): an ellipse, a
# rectangle or a random convex polygon of 3-8 sharp corners (drake_push/campaign/generator.py).
#
# Trial i draws, from numpy's default_rng([seed, i]):
# - a path from the origin in a uniformly random direction, one of (evenly)
#   straight | arc (left or right) | s_curve (left-right or right-left) | bspline (3-4
#   pieces of random curvature of either sign); length 0.6-1.6 m, radius of curvature
#   >= 0.4 m, total heading change <= 2 rad; mean speed 0.02-0.06 m/s (constant along
#   the path), so durations of 10-80 s;
# - an outline from a >= b, both in 0.15-0.30 m: the ellipse with those semi-axes, the
#   2a x 2b rectangle, or a polygon of 3-8 corners on that ellipse; mass 0.2-0.6 kg, the
#   inertia of the uniform lamina;
# - mu_f 0.3-0.8 (object-floor), mu 0.15-0.4 (robot-object), 2, 3 or 4 robots.
# The plant, the controller and the optimiser settings are the base scenario's (one set
# of gains for every task); truth = nominal. The orientation is held at 0.
#
# random_shapes with e-puck differential-drive robots: trial i draws the same task,
# outline, friction and team size as random_shapes' trial i, pushed by the robots of
# paper_bspline_3_differential.
name: random_shapes_differential
description: >
  random_shapes with e-puck differential-drive robots: the same trials (same seed), the
  robots of paper_bspline_3_differential.
base_scenario: paper_bspline_3_differential
trials: 100
seed: 11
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
  shapes: [ellipse, rectangle, polygon]
