# The Franka Hand of the Panda arm URDF (example-robot-data): the finger opening
# (distance between the two finger links, 2 x panda_finger_joint1) follows the
# human thumb-index fingertip distance: opening = 0.8 * d - 0.01 m.
description: Franka Hand (Panda), 1 actuated DOF (2 joints, one mimicking), distance retargeting
hand:
  urdf: erd://panda_description/urdf/panda.urdf
  root_link: panda_hand
  side: right
optimizer:
  type: distance
  target_joints: [panda_finger_joint1]     # the arm joints of this URDF are not the hand's
  fixed_joints: {panda_joint4: -1.571, panda_joint6: 1.571}
  scaling: 0.8
  offset: -0.01
  smoothness: 1.0e-3
  loss: {type: squared}
  pairs:
    - {links: [panda_leftfinger, panda_rightfinger], human: [4, 8]}
filter: {low_pass_alpha: 0.5}
