# Allegro hand, right (example-robot-data URDF), vector retargeting for teleoperation.
# Same formulation and weights as dex-retargeting's allegro_hand_right.yml (the
# peer): wrist -> thumb/index/middle/ring tips, scaling 1.6, Huber 0.02, beta 4e-3.
description: Allegro right hand, 16 DOF, vector retargeting (teleop)
hand:
  urdf: erd://allegro_hand_description/urdf/allegro_right_hand.urdf
  side: right
  wrist_to_root_rpy: [0.0, 0.0, 0.0]   # palm_link: +z along the fingers, +y towards the index/thumb
  # the Allegro URDF has no wrist link: the palm extends 0.095 m behind palm_link
  extra_links: {wrist: {parent: palm_link, xyz: [0.0, 0.0, -0.095]}}
optimizer:
  type: vector
  scaling: 1.6
  smoothness: 4.0e-3
  loss: {type: huber, delta: 0.02}
  vectors:
    - {origin: wrist, task: link_15.0_tip, human: [0, 4]}    # thumb
    - {origin: wrist, task: link_3.0_tip, human: [0, 8]}     # index
    - {origin: wrist, task: link_7.0_tip, human: [0, 12]}    # middle
    - {origin: wrist, task: link_11.0_tip, human: [0, 16]}   # ring
filter: {low_pass_alpha: 0.2}
