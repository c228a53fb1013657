# Robot models by name. URIs: erd:// (example-robot-data), pybullet_data://,
# project:// (this repository), or a path relative to this file.
# Robots (arm + hand compositions) are in config/robots/<name>.yaml.
arms:
  ur5:
    urdf: erd://ur_description/urdf/ur5_robot.urdf
    srdf: erd://ur_description/srdf/ur5.srdf
    base_link: base_link
    tip_link: tool0
  ur10:
    urdf: erd://ur_description/urdf/ur10_robot.urdf
    base_link: base_link
    tip_link: tool0
  xarm7:
    urdf: erd://xarm_description/urdf/xarm7.urdf
    base_link: link_base
    tip_link: link7
  xarm6:
    urdf: pybullet_data://xarm/xarm6_robot.urdf
    base_link: world
    tip_link: link6
  panda:
    urdf: erd://panda_description/urdf/panda.urdf
    base_link: panda_link0
    tip_link: panda_link8
  iiwa:
    urdf: pybullet_data://kuka_iiwa/model.urdf
    base_link: lbr_iiwa_link_0
    tip_link: lbr_iiwa_link_7
hands:
  allegro_right:
    urdf: erd://allegro_hand_description/urdf/allegro_right_hand.urdf
    root_link: palm_link
  allegro_left:
    urdf: erd://allegro_hand_description/urdf/allegro_left_hand.urdf
    root_link: palm_link
