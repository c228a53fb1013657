# UR10 arm + Allegro right hand, mounted like on the UR5 (tool0 is the flange face;
# the palm box extends 0.095 m behind palm_link). The base stands on the table:
# the table top is the plane z = 0 of the base frame.
robot:
  arm: ur10
  hand: allegro_right
  mount: {xyz: [0.0, 0.0, 0.095], rpy: [0.0, 0.0, 0.0]}
  # palm about 0.45 m above the table, fingers pointing down, hand open
  home: {shoulder_pan_joint: 0.0, shoulder_lift_joint: -1.57, elbow_joint: 1.57,
         wrist_1_joint: -1.57, wrist_2_joint: -1.57, wrist_3_joint: 0.0}
motion:
  rate_hz: 120
  limits:
    velocity_scale: 0.6
    position_padding: 0.02
    arm: {velocity: 1.5, acceleration: 8.0, jerk: 120.0}    # a longer, heavier arm than the UR5
    hand: {velocity: 3.0, acceleration: 30.0, jerk: 600.0}
  collision:
    margin: 0.01
    qp_buffer: 0.01
    influence_distance: 0.08
  workspace: {min: [0.15, -0.9, 0.03], max: [1.1, 0.9, 1.0]}
