# Beyond the paper (issue 9): a hairpin, 3 robots.
#
# Up 0.5 m along +y, a 180-degree turn of radius 0.3 m to the right, and 0.5 m back down
# along -y: the clamped uniform cubic B-spline of 13 control points taken at equal arc
# length along that path. 60 s, path length 1.90 m, mean speed 0.032 m/s, peak 0.08 m/s.
# The push reverses: the robots behind the object on the way up are in front of it on
# the way down. No per-scenario optimiser or controller overrides.
name: hairpin_3
description: "hairpin: a 180-degree turn of radius 0.3 m, 3 robots (beyond the paper)"
object:
  semi_axis_a: 0.5    # m (SPEC 2)
  semi_axis_b: 0.2    # m
  height: 0.05        # m
  mass: 0.3           # kg
  inertia: 0.0072     # kg m^2, the paper's value
robots:
  count: 3
  radius: 0.05        # m
  max_speed: 0.13     # m/s
friction:
  object_floor: 0.6
  robot_object: 0.2
task:
  kind: bspline
  duration: 60.0      # s
  order: 4
  points:             # m, world frame
    - [0.0, 0.0]
    - [0.0, 0.162]
    - [0.0, 0.324]
    - [0.0, 0.486]
    - [0.036, 0.642]
    - [0.146, 0.757]
    - [0.3, 0.8]
    - [0.454, 0.757]
    - [0.564, 0.642]
    - [0.6, 0.486]
    - [0.6, 0.324]
    - [0.6, 0.162]
    - [0.6, 0.0]
  orientation: 0.0    # rad
