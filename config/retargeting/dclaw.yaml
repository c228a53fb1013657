# D'Claw-style three-finger claw, robots/hands/dclaw.urdf, with a manual finger mapping (as in the
# paper): human thumb -> f0 (the +y finger), index -> f1, middle -> f2. The claw is symmetric, so a
# left operator hand drives it mirrored like a right one.
description: D'Claw-style claw, 9 DOF, vector retargeting with a manual finger mapping
hand:
  urdf: project://robots/hands/dclaw.urdf
  side: right
optimizer:
  type: vector
  scaling: 1.25
  smoothness: 4.0e-3
  loss: {type: huber, delta: 0.02}
  vectors:
    - {origin: base_link, task: f0_tip, human: [0, 4]}
    - {origin: base_link, task: f1_tip, human: [0, 8]}
    - {origin: base_link, task: f2_tip, human: [0, 12]}
    - {origin: f0_tip, task: f1_tip, human: [4, 8], weight: 0.5}     # thumb-index opening
filter: {low_pass_alpha: 0.3}
