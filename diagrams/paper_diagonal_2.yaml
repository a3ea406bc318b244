# Paper Fig. 10 (simulation): a path with a diagonal portion, 2 robots, on the
# 0.5 x 0.2 m (semi-axes) object; the half-size reading is small_diagonal_2, the real
# plywood ellipse of Fig. 11 is real_ellipse_diagonal_2.
#
# Reconstruction: straight segments at constant speed through the waypoints
# (0, 0) -> (0, 0.3) -> (0.5, 0.8) -> (0.5, 1.1) m: up, 45 degrees up-right, up.
# 36 s, path length 1.31 m, mean speed 0.036 m/s. The velocity jumps at the two corners.
# No per-scenario optimiser or controller overrides.
name: paper_diagonal_2
description: "diagonal (Fig. 10), 2 robots: up, diagonal up-right, up"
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
  kind: piecewise_linear
  duration: 36.0      # s
  points:             # m
    - [0.0, 0.0]
    - [0.0, 0.3]
    - [0.5, 0.8]
    - [0.5, 1.1]
  orientation: 0.0    # rad
baseline_theta: [5.497787143782138, 3.9269908169872414]  # [7/4, 5/4] pi
paper_theta: [5.1868, 3.7398]
