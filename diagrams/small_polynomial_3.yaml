# Half-size reading of paper_polynomial_3 (semi-axes 0.25 x 0.10 m, the SPEC's first reading), with no
# per-scenario overrides. Paper Fig. 9: polynomial task, 3 robots.
#
# Reconstruction: one cubic segment in normalised time s = t/T,
#   x(s) = 0.8 s^3,   y(s) = 1.2 s - 0.3 s^3,
# which leaves the origin along +y (dx/ds = 0) and arrives at (0.8, 0.9) m heading
# mostly +x (dx/ds = 2.4, dy/ds = 0.3). 35 s, path length 1.38 m, mean speed 0.040 m/s.
name: small_polynomial_3
description: "half-size object: polynomial (Fig. 9), 3 robots"
object:
  semi_axis_a: 0.25   # m
  semi_axis_b: 0.10   # m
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
  kind: polynomial
  duration: 35.0      # s
  coefficients_x: [0.0, 0.0, 0.0, 0.8]    # m, ascending powers of s
  coefficients_y: [0.0, 1.2, 0.0, -0.3]   # m
  orientation: 0.0    # rad
baseline_theta: [5.497787143782138, 4.71238898038469, 3.9269908169872414]  # [7/4, 3/2, 5/4] pi
paper_theta: [5.1121, 4.6237, 3.5693]
