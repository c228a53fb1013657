# Handover (collaboration): robot0 picks the tall cylinder, lifts it between
# the robots; robot1 grasps it and brings it to the green target on its side.
# Two operators (or one per robot) teleoperate robot0 and robot1.
description: two UR5 + Allegro side by side; robot0 hands a cylinder to robot1
physics: {rate_hz: 240, solver_iterations: 50}
table: {shape: box, size: [1.0, 1.8, 0.05], pose: {xyz: [0.45, 0.4, -0.025]}, friction: 0.8}
robots:
  - name: robot0
    robot: ur5_allegro
    base: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
    home: {shoulder_pan_joint: -0.714, shoulder_lift_joint: -1.9, elbow_joint: 2.427,
           wrist_1_joint: -0.528, wrist_2_joint: 0.857, wrist_3_joint: 0.0, joint_12.0: 0.263}
  - name: robot1
    robot: ur5_allegro
    base: {xyz: [0.0, 0.8, 0.0], rpy: [0.0, 0.0, 0.0]}
    # palm facing -y (towards robot0), fingers forward, wrist up
    home: {shoulder_pan_joint: -0.278, shoulder_lift_joint: -1.977, elbow_joint: 2.328,
           wrist_1_joint: -0.351, wrist_2_joint: 1.293, wrist_3_joint: 3.142, joint_12.0: 0.263}
objects:
  - name: baton
    shape: cylinder
    radius: 0.03
    length: 0.40
    mass: 0.15
    friction: 1.0
    pose: {xyz: [0.5, 0.1, 0.20]}
    randomize: {x: [-0.03, 0.03], y: [-0.04, 0.04], yaw: [-3.1416, 3.1416]}
task:
  type: handover
  object: baton
  giver: robot0
  receiver: robot1
  target: {xyz: [0.45, 0.62, 0.3], randomize: {x: [-0.05, 0.05], y: [-0.04, 0.04], z: [-0.04, 0.04]}}
  success_radius: 0.05
