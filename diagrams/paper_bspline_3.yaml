# Paper Fig. 6 and 8: b-spline task, 3 robots, optimal vs baseline contacts.
#
# Object: the paper's ellipse read as semi-axes 0.5 x 0.2 m (SPEC 2; issue 11): with this
# reading the paper's own Theta* leaves its robots 5.3 mm apart, an optimum on a
# collision constraint. The half-size reading is kept as small_bspline_3.
#
# Reconstruction (the paper publishes only the picture, without axis scales): a clamped
# uniform cubic B-spline that leaves the origin along +y, bends through a quarter turn
# and ends heading +x. 7 control points, 40 s, path length 1.82 m (1.8 object lengths),
# mean speed 0.045 m/s, peak 0.090 m/s (e-puck top speed: 0.13 m/s). Its tightest radius
# of curvature is 0.36 m, about the object's half length: a turn that the robots can
# push the 1 m object through. It is the half-size object's path, kept so that both
# readings are compared on one task. Desired orientation held at 0 rad, as in the paper. No per-scenario optimiser or controller overrides: the defaults of scenario.py.
name: paper_bspline_3
description: "b-spline (Fig. 6/8), 3 robots: +y first, then turning towards +x"
object:
  semi_axis_a: 0.5    # m (the paper's "principal axes 0.5 m and 0.2 m" read as semi-axes, SPEC 2)
  semi_axis_b: 0.2    # m
  height: 0.05        # m
  mass: 0.3           # kg
  inertia: 0.0072     # kg m^2, the paper's value (not m (a^2 + b^2) / 4 of a uniform ellipse)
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
  points:             # m, world frame
    - [0.0, 0.0]
    - [0.0, 0.3]
    - [0.0, 0.6]
    - [0.1, 0.9]
    - [0.4, 1.05]
    - [0.75, 1.1]
    - [1.0, 1.1]
  orientation: 0.0    # rad
baseline_theta: [5.497787143782138, 4.71238898038469, 3.9269908169872414]  # [7/4, 3/2, 5/4] pi
paper_theta: [5.112, 4.623, 3.569]
