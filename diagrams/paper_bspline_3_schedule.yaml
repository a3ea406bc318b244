# paper_bspline_3 with contact schedules switched on (issue 9, SPEC 12): optimizer.segments
# 0 plans the fewest segments (1, 2, ... up to optimizer.max_segments) whose plan is
# trackable. The base of the random_tasks_schedule campaign; the task, object, robots
# and every other setting are paper_bspline_3's.
name: paper_bspline_3_schedule
description: "paper_bspline_3 planning a contact schedule: the fewest trackable segments"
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
optimizer:
  segments: 0         # the fewest segments (up to max_segments) whose plan is trackable
paper_theta: [5.112, 4.623, 3.569]
