# xArm6 + Allegro right hand (the paper's real-robot setup) on the link6 flange;
# the palm box extends 0.095 m behind palm_link. The base stands on the table:
# the table top is the plane z = 0 of the base frame (link_base).
robot:
  arm: xarm6
  hand: allegro_right
  mount: {xyz: [0.0, 0.0, 0.095], rpy: [0.0, 0.0, 0.0]}
  # palm 0.35 m above the table at x = 0.42, palm down, fingers along +x (the retargeting home pose)
  home: {joint1: 0.0, joint2: -0.122, joint3: -0.295, joint4: 0.0, joint5: -1.154, joint6: -3.142}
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
