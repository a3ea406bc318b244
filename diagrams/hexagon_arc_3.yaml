# Beyond the paper: a regular hexagon pushed round a quarter-circle arc by 3 robots.
#
# Object: a regular hexagon of circumradius 0.3 m (sides 0.3 m, corners at 0, 60, ...,
# 300 degrees from the body x axis), corners rounded by 2 cm inside that outline, 5 cm tall, 0.4 kg, inertia null (the uniform lamina's). Task: a clamped
# cubic B-spline whose control points lie on a circle of radius 1 m, a quarter turn from
# +y to +x (path 1.5 m, 40 s). No per-scenario optimiser or controller overrides.
name: hexagon_arc_3
description: "quarter-circle arc, 3 robots, a 0.3 m hexagon with 2 cm round corners"
object:
  shape: polygon
  vertices:           # m, body frame, counter-clockwise
    - [0.3, 0.0]
    - [0.15, 0.2598076211353316]
    - [-0.15, 0.2598076211353316]
    - [-0.3, 0.0]
    - [-0.15, -0.2598076211353316]
    - [0.15, -0.2598076211353316]
  corner_radius: 0.02 # m
  height: 0.05        # m
  mass: 0.4           # kg
  inertia: null       # the uniform lamina's
robots:
  count: 3
  radius: 0.05        # m
  max_speed: 0.13     # m/s
friction:
  object_floor: 0.6
  robot_object: 0.2
task:
  kind: bspline
  duration: 40.0      # s
  order: 4
  points:             # m, world frame: on the circle of radius 1 m about (1, 0)
    - [0.0, 0.0]
    - [0.0341, 0.2588]
    - [0.134, 0.5]
    - [0.2929, 0.7071]
    - [0.5, 0.866]
    - [0.7412, 0.9659]
    - [1.0, 1.0]
  orientation: 0.0    # rad
baseline_theta: [5.497787143782138, 4.71238898038469, 3.9269908169872414]  # [7/4, 3/2, 5/4] pi
