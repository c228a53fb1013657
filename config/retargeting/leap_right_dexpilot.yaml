description: LEAP-style hand (right), DexPilot retargeting (precision grasps)
hand:
  urdf: project://robots/hands/leap_right.urdf
  side: right
optimizer:
  type: dexpilot
  scaling: 1.6
  smoothness: 4.0e-3
  loss: {type: huber, delta: 0.03}
  wrist_link: palm
  fingertip_links: [thumb_tip, index_tip, middle_tip, ring_tip]
filter: {low_pass_alpha: 0.2}
