# xArm7 + Allegro right hand on the link7 flange (link7's geometry ends at its
# origin; the palm box extends 0.095 m behind palm_link). The base stands on the
# table: the table top is the plane z = 0 of the base frame (link_base).
robot:
  arm: xarm7
  hand: allegro_right
  mount: {xyz: [0.0, 0.0, 0.095], rpy: [0.0, 0.0, 0.0]}
  # palm 0.35 m above the table at x = 0.45, fingers pointing down, hand open
  home: {joint1: 0.0, joint2: -0.1, joint3: 0.0, joint4: 1.19, joint5: 0.0, joint6: 1.29, joint7: 0.0}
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
  workspace: {min: [0.15, -0.55, 0.03], max: [0.7, 0.55, 0.75]}
