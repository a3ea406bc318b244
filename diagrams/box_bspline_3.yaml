# Beyond the paper: the b-spline task of Fig. 6/8 (paper_bspline_3's path) with a box.
#
# Object: a 0.6 x 0.4 m box (sharp corners), 5 cm tall, 0.4 kg; inertia null, i.e. the
# uniform lamina's m (l^2 + w^2) / 12 = 0.01733 kg m^2. Contact angles of a polygon are
# the polar angles of the robot centres (drake_push/model/polygon.py); the baseline is
# the paper's [7/4, 3/2, 5/4] pi read that way. No per-scenario optimiser or controller
# overrides: the defaults of scenario.py.
name: box_bspline_3
description: "b-spline (Fig. 6/8 path), 3 robots, a 0.6 x 0.4 m box"
object:
  shape: rectangle
  size: [0.6, 0.4]    # m, along the body x and y axes
  height: 0.05        # m
  mass: 0.4           # kg
  inertia: null       # the uniform lamina's, 0.4 (0.6^2 + 0.4^2) / 12 kg m^2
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
  points:             # m, world frame (paper_bspline_3's)
    - [0.0, 0.0]
    - [0.0, 0.3]
    - [0.0, 0.6]
    - [0.1, 0.9]
    - [0.4, 1.05]
    - [0.75, 1.1]
    - [1.0, 1.1]
  orientation: 0.0    # rad
baseline_theta: [5.497787143782138, 4.71238898038469, 3.9269908169872414]  # [7/4, 3/2, 5/4] pi
