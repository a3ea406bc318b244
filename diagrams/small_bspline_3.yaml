# Half-size reading of paper_bspline_3 (semi-axes 0.25 x 0.10 m, the SPEC's first reading), with no
# per-scenario overrides. Paper Fig. 6 and 8: b-spline task, 3 robots, optimal vs baseline contacts.
#
# Reconstruction (the paper publishes only the picture): a clamped uniform cubic
# B-spline that leaves the origin along +y, bends through a quarter turn and ends
# heading +x. 7 control points, 40 s, path length 1.82 m, mean speed 0.045 m/s (the
# e-puck's top speed is 0.13 m/s, so the robots keep a 3x speed reserve for feedback).
# Desired orientation held at 0 rad, as in the paper.
name: small_bspline_3
description: "half-size object: b-spline (Fig. 6/8), 3 robots: +y first, then turning towards +x"
object:
  semi_axis_a: 0.25   # m (paper: 0.5 m full axis)
  semi_axis_b: 0.10   # m (paper: 0.2 m full axis)
  height: 0.05        # m
  mass: 0.3           # kg
  inertia: 0.0072     # kg m^2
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
