# KUKA LBR iiwa (pybullet_data model) + the Inspire-style five-finger right hand
# (robots/hands/inspire_right.urdf). The flange face is 0.045 m out along
# link_7's z axis; the hand's base_link is its palm bottom (the palm extends
# along +z from it), so it is mounted on the flange face. The base stands on
# the table: the table top is the plane z = 0 of the base frame (lbr_iiwa_link_0).
robot:
  arm: iiwa
  hand: inspire_right
  mount: {xyz: [0.0, 0.0, 0.045], rpy: [0.0, 0.0, 0.0]}
  # palm 0.35 m above the table at x = 0.5, fingers pointing down, hand open
  home: {lbr_iiwa_joint_1: 0.0, lbr_iiwa_joint_2: 0.48, lbr_iiwa_joint_3: 0.0, lbr_iiwa_joint_4: -1.79,
         lbr_iiwa_joint_5: 0.0, lbr_iiwa_joint_6: 0.87, lbr_iiwa_joint_7: 0.0}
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
  workspace: {min: [0.2, -0.6, 0.03], max: [0.8, 0.6, 0.9]}
