# Allegro right, DexPilot retargeting: fingertip-pair distances switched on when the human pinches.
description: Allegro right hand, DexPilot retargeting (precision grasps)
hand:
  urdf: erd://allegro_hand_description/urdf/allegro_right_hand.urdf
  side: right
  extra_links: {wrist: {parent: palm_link, xyz: [0.0, 0.0, -0.095]}}
optimizer:
  type: dexpilot
  scaling: 1.6
  smoothness: 4.0e-3
  loss: {type: huber, delta: 0.03}
  wrist_link: wrist
  fingertip_links: [link_15.0_tip, link_3.0_tip, link_7.0_tip, link_11.0_tip]   # thumb first
  project_dist: 0.03     # human fingertip distance (m) that switches a pinch on ...
  escape_dist: 0.05      # ... and the larger one that switches it off (hysteresis)
filter: {low_pass_alpha: 0.2}
