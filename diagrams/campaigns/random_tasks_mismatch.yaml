# Random tasks against a perturbed plant: random_tasks' generator (paths, objects,
# friction, 2-4 robots) combined with paper_bspline_3_mismatch's perturbations of the
# truth and the sensing (see both files). Measured (24 trials, 2 workers, 176 s): 22 of
# 24 succeed; failures: a near-round 2-robot object that turned (diverged) and a robot
# out of contact 15.8 % of a task (README, "Campaign results").
name: random_tasks_mismatch
description: >
  random_tasks' generator against paper_bspline_3_mismatch's true plant: random paths,
  objects and teams, planned on the nominal model, run against perturbed mass, inertia,
  friction, CoM, a patch floor, pose noise and delay.
base_scenario: paper_bspline_3
trials: 24
seed: 13
generator:
  enabled: true
  path_kinds: [bspline, arc, s_curve, straight]
  path_length: {low: 0.6, high: 1.6}     # m
  mean_speed: {low: 0.02, high: 0.06}    # m/s
  min_turn_radius: 0.4                   # m
  max_turn: 2.0                          # rad
  semi_axes: {low: 0.15, high: 0.30}     # m
  mass: {low: 0.2, high: 0.6}            # kg
  object_floor: {low: 0.3, high: 0.8}
  robot_object: {low: 0.15, high: 0.4}
  robots: [2, 3, 4]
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
