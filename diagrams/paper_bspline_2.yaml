# Paper Fig. 7: the same b-spline task as paper_bspline_3, pushed by 2 robots, on the
# 0.5 x 0.2 m (semi-axes) object; the half-size reading is small_bspline_2.
# The paper gives no 2-robot baseline; ours is [7/4, 5/4] pi, symmetric below the object.
# No per-scenario optimiser or controller overrides.
name: paper_bspline_2
description: "b-spline (Fig. 7), 2 robots, same path as paper_bspline_3"
object:
  semi_axis_a: 0.5    # m (the paper's "principal axes 0.5 m and 0.2 m" read as semi-axes, SPEC 2)
  semi_axis_b: 0.2    # m
  height: 0.05        # m
  mass: 0.3           # kg
  inertia: 0.0072     # kg m^2, the paper's value (not m (a^2 + b^2) / 4 of a uniform ellipse)
robots:
  count: 2
  radius: 0.05        # m
  max_speed: 0.13     # m/s
friction:
  object_floor: 0.6
  robot_object: 0.2
task:
  kind: bspline
  duration: 40.0      # s
  order: 4
  points:             # m
    - [0.0, 0.0]
    - [0.0, 0.3]
    - [0.0, 0.6]
    - [0.1, 0.9]
    - [0.4, 1.05]
    - [0.75, 1.1]
    - [1.0, 1.1]
  orientation: 0.0    # rad
baseline_theta: [5.497787143782138, 3.9269908169872414]  # [7/4, 5/4] pi
paper_theta: [5.497, 3.734]
