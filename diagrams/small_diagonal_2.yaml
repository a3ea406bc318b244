# Half-size reading of paper_diagonal_2 (semi-axes 0.25 x 0.10 m, the SPEC's first reading), with no
# per-scenario overrides. Paper Fig. 10 (simulation) and Fig. 11 (real robots): a path with a diagonal portion,
# 2 robots.
#
# Reconstruction: straight segments at constant speed through the waypoints
# (0, 0) -> (0, 0.3) -> (0.5, 0.8) -> (0.5, 1.1) m: up, 45 degrees up-right, up.
# 36 s, path length 1.31 m, mean speed 0.036 m/s. The velocity jumps at the two corners.
name: small_diagonal_2
description: "half-size object: diagonal (Fig. 10), 2 robots: up, diagonal up-right, up"
object:
  semi_axis_a: 0.25   # m
  semi_axis_b: 0.10   # m
  height: 0.05        # m
  mass: 0.3           # kg
  inertia: 0.0072     # kg m^2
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
