# Allegro hand, left (example-robot-data URDF): the mirror of allegro_right.yaml.
description: Allegro left hand, 16 DOF, vector retargeting (teleop)
hand:
  urdf: erd://allegro_hand_description/urdf/allegro_left_hand.urdf
  side: left
  extra_links: {wrist: {parent: palm_link, xyz: [0.0, 0.0, -0.095]}}
optimizer:
  type: vector
  scaling: 1.6
  smoothness: 4.0e-3
  loss: {type: huber, delta: 0.02}
  vectors:
    - {origin: wrist, task: link_15.0_tip, human: [0, 4]}
    - {origin: wrist, task: link_3.0_tip, human: [0, 8]}
    - {origin: wrist, task: link_7.0_tip, human: [0, 12]}
    - {origin: wrist, task: link_11.0_tip, human: [0, 16]}
filter: {low_pass_alpha: 0.2}
