# UR5 arm + Allegro right hand (the palm box extends 0.095 m behind palm_link,
# so the hand is mounted 0.095 m out along the flange z axis).
# The robot base stands on the table: the table top is the plane z = 0 of the
# base frame (sim scenes place the base at the table-top height).
robot:
  arm: ur5
  hand: allegro_right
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
    # the hand picks objects off the table: at the sim's scripted lateral grasp of the relocate can the
    # ring finger is 7 mm above the table, so the hand's links keep 3 mm (+ qp_buffer) from the scene's
    # obstacles instead of the arm's 10 mm
    hand_obstacle_margin: 0.003
    # the thumb base and proximal links cannot reach the arm's last link (wrist_3_link is rigid to the
    # palm; over the thumb's whole joint range they stay >= 5.1 / 10.2 mm apart), but closing the thumb
    # comes within the 10 mm margin + buffer, which blocked the power grasp's thumb
    allowed_pairs: [[wrist_3_link, "link_13.0"], [wrist_3_link, "link_14.0"]]
  workspace: {min: [0.1, -0.6, 0.03], max: [0.8, 0.6, 0.75]}
