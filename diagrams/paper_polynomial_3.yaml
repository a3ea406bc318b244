# Paper Fig. 9: polynomial task, 3 robots, on the 0.5 x 0.2 m (semi-axes) object; the
# half-size reading is small_polynomial_3.
#
# Reconstruction: one cubic segment in normalised time s = t/T,
#   x(s) = 0.8 s^3,   y(s) = 1.2 s - 0.3 s^3,
# which leaves the origin along +y (dx/ds = 0) and arrives at (0.8, 0.9) m heading
# mostly +x (dx/ds = 2.4, dy/ds = 0.3). 35 s, path length 1.38 m, mean speed 0.040 m/s.
# No per-scenario optimiser or controller overrides.
name: paper_polynomial_3
description: "polynomial (Fig. 9), 3 robots"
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
  kind: polynomial
  duration: 35.0      # s
  coefficients_x: [0.0, 0.0, 0.0, 0.8]    # m, ascending powers of s
  coefficients_y: [0.0, 1.2, 0.0, -0.3]   # m
  orientation: 0.0    # rad
baseline_theta: [5.497787143782138, 4.71238898038469, 3.9269908169872414]  # [7/4, 3/2, 5/4] pi
paper_theta: [5.1121, 4.6237, 3.5693]
