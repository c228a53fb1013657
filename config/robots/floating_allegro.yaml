# A free-floating Allegro right hand: no arm, a 6-DOF wrist (float_x, float_y,
# float_z prismatic, then float_roll, float_pitch, float_yaw revolute about the
# successive x, y, z axes; base frame float_base). That chain is singular when
# the wrist z axis is along the base x axis, so the hand is mounted turned by
# +90 deg about y (fingers along the wrist x axis): at the home (all angles 0)
# the fingers point forward (+x), the palm faces down, far from the singularity,
# which is then only reached with the palm facing forward or backward.
# The table top is the plane z = 0 of the base frame.
robot:
  arm: floating
  hand: allegro_right
  mount: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 1.5707963267948966, 0.0]}
  home: {float_x: 0.0, float_y: 0.0, float_z: 0.25}
motion:
  rate_hz: 120
  limits:
    velocity_scale: 0.6
    position_padding: 0.02
    arm: {velocity: 3.0, acceleration: 12.0, jerk: 120.0}     # the wrist rotations (rad/s ...)
    hand: {velocity: 3.0, acceleration: 30.0, jerk: 600.0}
    joints:
      "float_[xyz]": {velocity: 1.0, acceleration: 4.0, jerk: 40.0}   # the wrist translations (m/s ...)
  collision:
    margin: 0.01
    qp_buffer: 0.01
    influence_distance: 0.08
  workspace: {min: [-0.5, -0.5, 0.03], max: [0.8, 0.5, 0.6]}     # the relocate_floating palm reaches to x 0.58
