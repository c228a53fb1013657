# Franka Panda with its own gripper (the Franka Hand is part of the arm URDF:
# panda_hand is the hand root, panda_finger_joint1/2 the hand joints, joint2
# mimics joint1). The base stands on the table: the table top is the plane
# z = 0 of the base frame (panda_link0).
robot:
  arm: panda
  # the SRDF "default" state, gripper open
  home: {panda_joint1: 0.0, panda_joint2: -0.785, panda_joint3: 0.0, panda_joint4: -2.356,
         panda_joint5: 0.0, panda_joint6: 1.571, panda_joint7: 0.785,
         panda_finger_joint1: 0.035, panda_finger_joint2: 0.035}
motion:
  rate_hz: 120
  limits:
    velocity_scale: 0.6
    position_padding: 0.02
    arm: {velocity: 2.0, acceleration: 10.0, jerk: 150.0}
    hand: {velocity: 0.1, acceleration: 1.0, jerk: 20.0}       # prismatic fingers (m/s ...)
  collision:
    margin: 0.01
    qp_buffer: 0.01
    influence_distance: 0.08
  workspace: {min: [0.15, -0.6, 0.03], max: [0.75, 0.6, 0.8]}
# the gripper is part of the arm URDF: its retargeting config (thumb-index distance -> opening)
retargeting:
  config: ../retargeting/panda_hand.yaml
