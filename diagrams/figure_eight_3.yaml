# Beyond the paper (issue 9): a figure-eight of 0.6 m x 0.7 m, 3 robots.
#
# The object's centre runs a lemniscate of Gerono, x = 0.35 sin 2 phi, y = 0.35 sin phi,
# through the origin twice: the clamped uniform cubic B-spline of 21 control points taken
# at equal arc length along it (the spline's corners round the curve's tips, hence 0.6 m
# wide). 80 s, path length 2.97 m, mean speed 0.037 m/s, peak 0.11 m/s. The object must
# be pushed every way round while its orientation is held at 0: fixed contacts cannot
# (issue 9), a contact schedule (optimizer.segments) can re-position the robots.
# No per-scenario optimiser or controller overrides.
name: figure_eight_3
description: "figure-eight, 0.6 x 0.7 m, 3 robots (beyond the paper)"
object:
  semi_axis_a: 0.5    # m (SPEC 2)
  semi_axis_b: 0.2    # m
  height: 0.05        # m
  mass: 0.3           # kg
  inertia: 0.0072     # kg m^2, the paper's value
robots:
  count: 3
  radius: 0.05        # m
  max_speed: 0.13     # m/s
friction:
  object_floor: 0.6
  robot_object: 0.2
task:
  kind: bspline
  duration: 80.0      # s
  order: 4
  points:             # m, world frame
    - [0.0, 0.0]
    - [0.147, 0.075]
    - [0.287, 0.162]
    - [0.321, 0.292]
    - [0.165, 0.34]
    - [0.0, 0.35]
    - [-0.165, 0.34]
    - [-0.321, 0.292]
    - [-0.287, 0.162]
    - [-0.147, 0.075]
    - [0.0, 0.0]
    - [0.147, -0.075]
    - [0.287, -0.162]
    - [0.321, -0.292]
    - [0.165, -0.34]
    - [0.0, -0.35]
    - [-0.165, -0.34]
    - [-0.321, -0.292]
    - [-0.287, -0.162]
    - [-0.147, -0.075]
    - [0.0, 0.0]
  orientation: 0.0    # rad
