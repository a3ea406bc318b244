# Monte-Carlo under poorer sensing and a larger model mismatch than
# paper_bspline_3_mismatch: the paper's polynomial task with 3 holonomic robots, planned
# and controlled with the nominal parameters, simulated against a plant whose
# parameters are drawn per trial:
# - mass and inertia +-35 % (independently), mu_f +-30 %, mu +-40 % (uniform, relative
#   to the nominal values);
# - the centre of mass up to 3 cm from the ellipse's centre (uniform in the disc);
# - a floor of 0.5 m square patches, each with its own mu_f within +-25 % of the
#   trial's true mu_f;
# - poses at 30 Hz (every 4th control tick) with noise 2 mm / 0.02 rad (std), 40 ms
#   late (5 control ticks, 39.1 ms).
name: paper_polynomial_3_poor_sensing
description: >
  paper_polynomial_3 against a true plant that differs more from the nominal model
  (mass, inertia, friction, centre of mass, a patchier floor) with poorer sensing:
  30 Hz poses with 2 mm / 0.02 rad noise, 40 ms late.
base_scenario: paper_polynomial_3
trials: 100
seed: 23
perturbations:
  - {field: truth.mass, distribution: uniform, mode: relative, low: -0.35, high: 0.35}
  - {field: truth.inertia, distribution: uniform, mode: relative, low: -0.35, high: 0.35}
  - {field: truth.object_floor, distribution: uniform, mode: relative, low: -0.30, high: 0.30}
  - {field: truth.robot_object, distribution: uniform, mode: relative, low: -0.40, high: 0.40}
  - {field: truth.com_offset, distribution: disc, mode: absolute, high: 0.03}
  - {field: truth.floor_patches.size, distribution: constant, mode: absolute, mean: 0.5}
  - {field: truth.floor_patches.spread, distribution: constant, mode: absolute, mean: 0.25}
  - {field: controller.pose_noise_position, distribution: constant, mode: absolute, mean: 0.002}
  - {field: controller.pose_noise_orientation, distribution: constant, mode: absolute, mean: 0.02}
  - {field: controller.pose_rate, distribution: constant, mode: absolute, mean: 30.0}
  - {field: controller.pose_delay, distribution: constant, mode: absolute, mean: 0.04}
