description: Inspire-style hand (right), DexPilot retargeting (precision grasps)
hand:
  urdf: project://robots/hands/inspire_right.urdf
  side: right
optimizer:
  type: dexpilot
  scaling: 1.1
  smoothness: 4.0e-3
  loss: {type: huber, delta: 0.03}
  wrist_link: base_link
  fingertip_links: [thumb_tip, index_tip, middle_tip, ring_tip, little_tip]
filter: {low_pass_alpha: 0.3}
