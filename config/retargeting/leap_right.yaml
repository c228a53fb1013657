# LEAP-style hand (right), robots/hands/leap_right.urdf: 16 DOF, about 1.6x a human hand.
description: LEAP-style hand (right), 16 DOF, vector retargeting (teleop)
hand:
  urdf: project://robots/hands/leap_right.urdf
  side: right
optimizer:
  type: vector
  scaling: 1.6
  smoothness: 4.0e-3
  loss: {type: huber, delta: 0.02}
  vectors:
    - {origin: palm, task: thumb_tip, human: [0, 4]}
    - {origin: palm, task: index_tip, human: [0, 8]}
    - {origin: palm, task: middle_tip, human: [0, 12]}
    - {origin: palm, task: ring_tip, human: [0, 16]}
filter: {low_pass_alpha: 0.2}
