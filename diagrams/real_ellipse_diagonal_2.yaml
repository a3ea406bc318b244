# Paper Fig. 11 stand-in: the real experiment's plywood ellipse, "principal axes 0.255 m
# and 0.175 m" read as semi-axes (the same reading as the simulated object, SPEC 2/7),
# pushed by 2 robots along the diagonal task of paper_diagonal_2.
#
# Its mass is not given: 5 mm plywood at ~600 kg/m^3 over pi a b = 0.140 m^2 gives
# 0.42 kg; the inertia is the uniform lamina's m (a^2 + b^2) / 4. The prism is kept 5 cm
# tall so that the simulated robots' bumpers meet its side. The paper's Theta* is the
# one it reports for this task (Fig. 10 and 11). The paper's real run had motion capture
# + EKF; reproduce also runs it with 1 mm / 0.01 rad pose noise.
# No per-scenario optimiser or controller overrides.
name: real_ellipse_diagonal_2
description: "diagonal (Fig. 11 stand-in), 2 robots, the real 0.255 x 0.175 m plywood ellipse"
object:
  semi_axis_a: 0.255  # m
  semi_axis_b: 0.175  # m
  height: 0.05        # m
  mass: 0.42          # kg (estimated)
  inertia: 0.01004    # kg m^2, 0.42 (0.255^2 + 0.175^2) / 4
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
