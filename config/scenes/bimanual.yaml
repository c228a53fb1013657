# Bimanual: one operator's two hands drive two UR5 + Allegro arms side by side,
# the right hand the right arm (robot_right, Allegro right hand), the left hand the
# left arm (robot_left, Allegro left hand, 0.8 m to its left: +y, which is where the
# operator's left hand maps to). A tray lies between them for a two-handed lift.
description: two UR5 + Allegro arms side by side (right and left hand) for one bimanual operator
physics: {rate_hz: 240, solver_iterations: 50}
table: {shape: box, size: [1.0, 1.8, 0.05], pose: {xyz: [0.45, 0.4, -0.025]}, friction: 0.8}
robots:
  - name: robot_right
    robot: ur5_allegro
    base: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
    # elbow up, palm facing +y (towards the other arm) with the fingers forward
    home: {shoulder_pan_joint: -0.714, shoulder_lift_joint: -1.9, elbow_joint: 2.427,
           wrist_1_joint: -0.528, wrist_2_joint: 0.857, wrist_3_joint: 0.0, joint_12.0: 0.263}
  - name: robot_left
    robot: ur5_allegro_left
    base: {xyz: [0.0, 0.8, 0.0], rpy: [0.0, 0.0, 0.0]}
    # the mirror image of robot_right's home (palm, index and thumb tips mirrored in its base's
    # xz plane, solved by IK): palm facing -y (towards the other arm), fingers forward
    home: {shoulder_pan_joint: -0.276, shoulder_lift_joint: -1.9, elbow_joint: 2.425,
           wrist_1_joint: -0.524, wrist_2_joint: 1.295, wrist_3_joint: 3.142, joint_12.0: 0.263}
objects:
  - name: tray
    shape: box
    size: [0.16, 0.40, 0.03]
    mass: 0.3
    friction: 1.0
    pose: {xyz: [0.5, 0.4, 0.015]}
task:
  type: none
