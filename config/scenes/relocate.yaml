# Relocate (the paper's task): pick the can from the table and bring it to the
# green target in the air. World frame: z up, the table top at z = 0.
description: UR5 + Allegro; pick a can and bring it to a random target position
physics: {rate_hz: 240, solver_iterations: 50}
table: {shape: box, size: [1.0, 1.4, 0.05], pose: {xyz: [0.45, 0.0, -0.025]}, friction: 0.8}
robots:
  - name: robot0
    robot: ur5_allegro
    base: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
    # elbow up, palm facing +y with the fingers forward (the scripted grasp's start)
    home: {shoulder_pan_joint: -0.714, shoulder_lift_joint: -1.9, elbow_joint: 2.427,
           wrist_1_joint: -0.528, wrist_2_joint: 0.857, wrist_3_joint: 0.0, joint_12.0: 0.263}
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
