# paper_bspline_3 with the paper's robots: e-puck differential drive (issue 10, SPEC 11):
# wheels 20.5 mm, axle 53 mm, top speed 0.13 m/s, no sideways slip, input-output feedback
# linearisation of a point robots.control_point ahead of the axle. The task, object and
# defaults are paper_bspline_3's; only the robots' drive differs.
name: paper_bspline_3_differential
description: "paper_bspline_3 with e-puck differential-drive robots"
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
  drive: differential # e-puck: wheels 20.5 mm, axle 53 mm (the defaults)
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
