# Paper Fig. 11's task (the real experiment's diagonal path, paper_diagonal_2's) with a
# 0.3 x 0.2 m box and 2 robots, beside real_ellipse_diagonal_2.
#
# Object: a 0.3 x 0.2 m box of 5 mm plywood at ~600 kg/m^3 (0.18 kg; real_ellipse's
# estimate, scaled by area), kept 5 cm tall so that the robots' bumpers meet its side;
# inertia null, the uniform lamina's m (l^2 + w^2) / 12. No per-scenario optimiser or
# controller overrides.
name: real_box_diagonal_2
description: "diagonal (Fig. 11 task), 2 robots, a 0.3 x 0.2 m box"
object:
  shape: rectangle
  size: [0.3, 0.2]    # m
  height: 0.05        # m
  mass: 0.18          # kg (estimated)
  inertia: null       # the uniform lamina's, 0.18 (0.3^2 + 0.2^2) / 12 kg m^2
robots:
  count: 2
  radius: 0.05        # m
  max_speed: 0.13     # m/s
friction:
  object_floor: 0.6
  robot_object: 0.2
task:
  kind: piecewise_linear
  duration: 36.0      # s
  points:             # m
    - [0.0, 0.0]
    - [0.0, 0.3]
    - [0.5, 0.8]
    - [0.5, 1.1]
  orientation: 0.0    # rad
baseline_theta: [5.497787143782138, 3.9269908169872414]  # [7/4, 5/4] pi
