# Open door (the paper's task): turn the lever down to release the latch, then
# pull the door open on its hinge (towards the robot).
description: UR5 + Allegro; turn a lever and pull a hinged door open
physics: {rate_hz: 240, solver_iterations: 50}
table: {shape: box, size: [1.0, 1.4, 0.05], pose: {xyz: [0.45, 0.0, -0.025]}, friction: 0.8}
robots:
  - name: robot0
    robot: ur5_allegro
    base: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
    home: {shoulder_pan_joint: -0.714, shoulder_lift_joint: -1.9, elbow_joint: 2.427,
           wrist_1_joint: -0.528, wrist_2_joint: 0.857, wrist_3_joint: 0.0, joint_12.0: 0.263}
objects:
  - name: door
    model: door
    shape: box                # what a viewer draws for "door" (the panel; pose = panel centre)
    size: [0.40, 0.025, 0.55]
    width: 0.40
    height: 0.55
    lever_height: 0.40
    lever_length: 0.14
    friction: 1.0
    # the frame's origin is the hinge line on the table; yaw -90 deg: the panel extends
    # along world -y from the hinge and opens towards the robot (-x)
    pose: {xyz: [0.62, 0.22, 0.0], rpy: [0.0, 0.0, -1.5708]}
    randomize: {x: [-0.04, 0.04], y: [-0.05, 0.05], yaw: [-0.15, 0.15]}
task:
  type: open_door
  object: door
  latch_release: 0.6
  open_angle: 0.5
