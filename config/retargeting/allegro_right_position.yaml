# Allegro right, position retargeting (offline): fingertips and middle joints at the scaled
# human keypoint positions, the human wrist placed at the Allegro wrist (0.095 m behind palm_link).
description: Allegro right hand, position retargeting (offline)
hand:
  urdf: erd://allegro_hand_description/urdf/allegro_right_hand.urdf
  side: right
optimizer:
  type: position
  scaling: 1.6
  smoothness: 1.0e-3
  loss: {type: huber, delta: 0.02}
  offset: [0.0, 0.0, -0.095]
  links:
    - {link: link_15.0_tip, human: 4}
    - {link: link_3.0_tip, human: 8}
    - {link: link_7.0_tip, human: 12}
    - {link: link_11.0_tip, human: 16}
    - {link: link_14.0, human: 3}
    - {link: link_2.0, human: 6}
    - {link: link_6.0, human: 10}
    - {link: link_10.0, human: 14}
filter: {low_pass_alpha: 1.0}
