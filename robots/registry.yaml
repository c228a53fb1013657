# Robot models by name. URIs: erd:// (example-robot-data), pybullet_data://,
# project:// (this repository), or a path relative to this file.
# Robots (arm + hand compositions) are in config/robots/<name>.yaml.
arms:
  # base_link: the frame wrist targets are expressed in; tip_link: the flange a
  # hand is mounted on (robot.mount is the hand root in this frame). Verified by
  # anyteleop_motion/test/test_registry_arms.py (links exist, chain base->tip).
  # srdf: its <disable_collisions> pairs are honoured by the motion collision model.
  ur5:
    urdf: erd://ur_description/urdf/ur5_robot.urdf
    srdf: erd://ur_description/srdf/ur5.srdf
    base_link: base_link
    tip_link: tool0            # flange face (wrist_3 geometry ends at z = 0)
  ur10:
    urdf: erd://ur_description/urdf/ur10_robot.urdf
    srdf: erd://ur_description/srdf/ur5.srdf   # same links and kinematic structure as the UR5
    base_link: base_link
    tip_link: tool0            # flange face
  xarm7:
    urdf: erd://xarm_description/urdf/xarm7.urdf
    srdf: erd://xarm_description/srdf/xarm7.srdf
    base_link: link_base
    tip_link: link7            # flange face (link7 geometry ends at z = 0)
  xarm6:
    urdf: pybullet_data://xarm/xarm6_robot.urdf
    base_link: link_base
    tip_link: link6
  panda:
    # The URDF includes the Franka Hand: panda_finger_joint1/2 are its hand
    # joints (joint2 mimics joint1) and panda_hand is the hand root.
    urdf: erd://panda_description/urdf/panda.urdf
    srdf: erd://panda_description/srdf/panda.srdf
    base_link: panda_link0
    tip_link: panda_hand
  iiwa:
    urdf: pybullet_data://kuka_iiwa/model.urdf
    base_link: lbr_iiwa_link_0
    tip_link: lbr_iiwa_link_7  # the flange face is 0.045 m out along z (link_7 geometry)
hands:
  allegro_right:
    urdf: erd://allegro_hand_description/urdf/allegro_right_hand.urdf
    root_link: palm_link
    retargeting: ../config/retargeting/allegro_right.yaml
  allegro_left:
    urdf: erd://allegro_hand_description/urdf/allegro_left_hand.urdf
    root_link: palm_link
    retargeting: ../config/retargeting/allegro_left.yaml
  # hands authored in this repository (robots/hands/generate_hands.py; docs/retargeting.md)
  inspire_right:
    urdf: project://robots/hands/inspire_right.urdf
    root_link: base_link
    retargeting: ../config/retargeting/inspire_right.yaml
  inspire_left:
    urdf: project://robots/hands/inspire_left.urdf
    root_link: base_link
    retargeting: ../config/retargeting/inspire_left.yaml
  leap_right:
    urdf: project://robots/hands/leap_right.urdf
    root_link: palm
    retargeting: ../config/retargeting/leap_right.yaml
  leap_left:
    urdf: project://robots/hands/leap_left.urdf
    root_link: palm
    retargeting: ../config/retargeting/leap_left.yaml
  dclaw:
    urdf: project://robots/hands/dclaw.urdf
    root_link: base_link
    retargeting: ../config/retargeting/dclaw.yaml
  parallel_gripper:
    urdf: project://robots/hands/parallel_gripper.urdf
    root_link: gripper_base
    retargeting: ../config/retargeting/parallel_gripper.yaml
