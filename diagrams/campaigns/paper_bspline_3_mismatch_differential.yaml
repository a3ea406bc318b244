# paper_bspline_3_mismatch with e-puck differential-drive robots (issue 10).
# Monte-Carlo under model mismatch (issue 7, SPEC 10): the paper's b-spline task with
# 3 robots, planned and controlled with the nominal parameters, simulated against a
# plant whose parameters are drawn per trial:
# - mass and inertia +-20 % (independently), mu_f +-20 %, mu +-25 % (uniform, relative
#   to the nominal values);
# - the centre of mass up to 1 cm from the ellipse's centre (uniform in the disc);
# - a floor of 0.5 m square patches, each with its own mu_f within +-15 % of the
#   trial's true mu_f (the patch coefficients drawn from the trial's seed); the 1 m
#   object lies on 2-4 patches at a time (0.25 m patches cost 2x the run time: README);
# - pose noise 1 mm / 0.01 rad (std), measured 20 ms late (delays are whole control
#   ticks: 3 x 1/128 s = 23.4 ms).
name: paper_bspline_3_mismatch_differential
description: >
  paper_bspline_3 with e-puck differential-drive robots against a true plant that
  differs from the nominal model: mass, inertia, friction, centre of mass, a patchy
  floor, pose noise and delay.
base_scenario: paper_bspline_3_differential
trials: 200
seed: 11
perturbations:
  - {field: truth.mass, distribution: uniform, mode: relative, low: -0.20, high: 0.20}
  - {field: truth.inertia, distribution: uniform, mode: relative, low: -0.20, high: 0.20}
  - {field: truth.object_floor, distribution: uniform, mode: relative, low: -0.20, high: 0.20}
  - {field: truth.robot_object, distribution: uniform, mode: relative, low: -0.25, high: 0.25}
  - {field: truth.com_offset, distribution: disc, mode: absolute, high: 0.01}
  - {field: truth.floor_patches.size, distribution: constant, mode: absolute, mean: 0.5}
  - {field: truth.floor_patches.spread, distribution: constant, mode: absolute, mean: 0.15}
  - {field: controller.pose_noise_position, distribution: constant, mode: absolute, mean: 0.001}
  - {field: controller.pose_noise_orientation, distribution: constant, mode: absolute, mean: 0.01}
  - {field: controller.pose_delay, distribution: constant, mode: absolute, mean: 0.02}
