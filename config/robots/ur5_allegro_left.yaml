# UR5 arm + Allegro LEFT hand: the left arm of a bimanual pair (config/scenes/bimanual.yaml),
# mounted as in ur5_allegro.yaml (the palm box extends 0.095 m behind palm_link). The
# retargeting is the hand's registry entry (config/retargeting/allegro_left.yaml, side: left).
# The robot base stands on the table: the table top is the plane z = 0 of the base frame.
robot:
  arm: ur5
  hand: allegro_left
  mount: {xyz: [0.0, 0.0, 0.095], rpy: [0.0, 0.0, 0.0]}
  # palm 0.34 m above the table at x = 0.49, fingers pointing down, hand open
  home: {shoulder_pan_joint: 0.0, shoulder_lift_joint: -1.57, elbow_joint: 1.57,
         wrist_1_joint: -1.57, wrist_2_joint: -1.57, wrist_3_joint: 0.0}
motion:
  rate_hz: 120
  limits:
    velocity_scale: 0.6
    position_padding: 0.02
    arm: {velocity: 2.0, acceleration: 10.0, jerk: 150.0}
    hand: {velocity: 3.0, acceleration: 30.0, jerk: 600.0}
  collision:
    margin: 0.01
    qp_buffer: 0.01
    influence_distance: 0.08
    damper_gain: 0.5
    self_collision: true
    finger_collision: false
    # as ur5_allegro.yaml (the left hand is its mirror image, mounted the same way): the hand's links keep
    # 3 mm (+ qp_buffer) from the scene's obstacles, and the thumb base and proximal links, which cannot
    # reach the arm's last link, are not checked against it
    hand_obstacle_margin: 0.003
    allowed_pairs: [[wrist_3_link, "link_13.0"], [wrist_3_link, "link_14.0"]]
  workspace: {min: [0.1, -0.6, 0.03], max: [0.8, 0.6, 0.75]}
