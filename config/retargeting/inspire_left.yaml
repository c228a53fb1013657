# Inspire RH56DFX-style five-finger hand (left), robots/hands/inspire_left.urdf: 6 actuated joints,
# 6 mimic joints (coupled distal joints) that the optimiser drives through their source joints.
description: Inspire-style hand (left), 12 joints / 6 actuated, vector retargeting (teleop)
hand:
  urdf: project://robots/hands/inspire_left.urdf
  side: left
optimizer:
  type: vector
  scaling: 1.1
  smoothness: 4.0e-3
  loss: {type: huber, delta: 0.02}
  vectors:
    - {origin: base_link, task: thumb_tip, human: [0, 4]}
    - {origin: base_link, task: index_tip, human: [0, 8]}
    - {origin: base_link, task: middle_tip, human: [0, 12]}
    - {origin: base_link, task: ring_tip, human: [0, 16]}
    - {origin: base_link, task: little_tip, human: [0, 20]}
filter: {low_pass_alpha: 0.3}
