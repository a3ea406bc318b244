# Half-size reading of paper_bspline_2 (semi-axes 0.25 x 0.10 m, the SPEC's first reading), with no
# per-scenario overrides. Paper Fig. 7: the same b-spline task as paper_bspline_3, pushed by 2 robots.
# The paper gives no 2-robot baseline; ours is [7/4, 5/4] pi, symmetric below the object.
name: small_bspline_2
description: "half-size object: b-spline (Fig. 7), 2 robots, same path as paper_bspline_3"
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
