# Flip mug (the paper's task): the mug lies on its side, opening towards the
# robot; turn it upright (90 deg) so it stands on the table.
description: UR5 + Allegro; rotate a lying mug upright
physics: {rate_hz: 240, solver_iterations: 50}
table: {shape: box, size: [1.0, 1.4, 0.05], pose: {xyz: [0.45, 0.0, -0.025]}, friction: 0.8}
robots:
  - name: robot0
    robot: ur5_allegro
    base: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
    home: {shoulder_pan_joint: -0.714, shoulder_lift_joint: -1.9, elbow_joint: 2.427,
           wrist_1_joint: -0.528, wrist_2_joint: 0.857, wrist_3_joint: 0.0, joint_12.0: 0.263}
objects:
  - name: mug
    model: mug
    shape: cylinder          # what a viewer draws (the mug's body; its frame is the body's centre)
    radius: 0.04
    length: 0.10
    mass: 0.15
    friction: 1.0
    # lying: mug axis (+z, towards the opening) along world -x, handle (+x) up
    pose: {xyz: [0.52, 0.0, 0.04], rpy: [0.0, -1.5708, 0.0]}
    randomize: {x: [-0.04, 0.04], y: [-0.06, 0.06], yaw: [-0.35, 0.35]}
task:
  type: flip_mug
  object: mug
  upright_tolerance_deg: 15
