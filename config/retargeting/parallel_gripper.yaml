# Parallel-jaw gripper, robots/hands/parallel_gripper.urdf: the jaw opening (distance between the pads)
# follows the human thumb-index fingertip distance: opening = 0.8 * d - 0.01 m (closed below 1.25 cm).
description: Parallel-jaw gripper, 1 actuated DOF (2 joints), distance retargeting
hand:
  urdf: project://robots/hands/parallel_gripper.urdf
  side: right
optimizer:
  type: distance
  scaling: 0.8
  offset: -0.01
  smoothness: 1.0e-3
  loss: {type: squared}
  pairs:
    - {links: [left_pad, right_pad], human: [4, 8]}
filter: {low_pass_alpha: 0.5}
