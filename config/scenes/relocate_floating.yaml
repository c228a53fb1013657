# Relocate with the paper's floating-hand variant: an Allegro hand on a free
# 6-DOF wrist (config/robots/floating_allegro.yaml: float_x..float_yaw), no arm.
description: floating Allegro hand; pick a can and bring it to a random target position
physics: {rate_hz: 240, solver_iterations: 50}
table: {shape: box, size: [1.0, 1.4, 0.05], pose: {xyz: [0.45, 0.0, -0.025]}, friction: 0.8}
robots:
  - name: robot0
    robot: floating_allegro
    base: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
    # palm facing +y with the fingers forward (float_roll +90 deg from the palm-down home)
    home: {float_x: 0.4, float_y: -0.05, float_z: 0.2, float_roll: 1.5708, joint_12.0: 0.263}
objects:
  - name: can
    shape: cylinder
    radius: 0.03
    length: 0.12
    mass: 0.1
    friction: 1.0
    pose: {xyz: [0.5, 0.0, 0.06]}
    randomize: {x: [-0.04, 0.04], y: [-0.05, 0.05], yaw: [-3.1416, 3.1416]}
task:
  type: relocate
  object: can
  target: {xyz: [0.45, 0.1, 0.22], randomize: {x: [-0.08, 0.08], y: [-0.08, 0.08], z: [-0.05, 0.05]}}
  success_radius: 0.03
