# Bimanual teleoperation: one operator, both hands. The synthetic operator shows both
# hands to one camera (each hand with its own scripted motion); the detector (hands: both)
# publishes a detection per hand per frame; one fusion per hand (handedness right / left,
# out on /operator0/right/operator_hand and /operator0/left/operator_hand); the right hand
# drives robot_right (UR5 + Allegro right), the left hand robot_left (UR5 + Allegro left),
# side by side in the bimanual scene; one web viewer shows both robots and both hands.
#
#   .venv/bin/anyteleop launch config/graphs/bimanual.yaml duration:=60
description: one operator's two hands, two UR5 + Allegro arms (right and left hand) side by side
args:
  duration: 0                   # s of demo once the pipeline is up (0 = until Ctrl-C)
  right_motion: bimanual_right  # synthetic/motions.yaml
  left_motion: bimanual_left
  background: plain
  bag: "bags/bimanual_{stamp}"
  summary: results/bimanual_summary.json
  port: 7070
include:
  - file: config/graphs/parts/operator_synthetic.yaml
    args: {operator: /operator0, rig: front_far, motion: "${arg:right_motion}", left_motion: "${arg:left_motion}",
           hand: both, fusion: false, background: "${arg:background}"}
  - file: config/graphs/parts/hand_fusion.yaml
    args: {operator: /operator0, hand: right}
  - file: config/graphs/parts/hand_fusion.yaml
    args: {operator: /operator0, hand: left}
  - file: config/graphs/parts/robot.yaml
    args: {robot_ns: /robot_right, robot: ur5_allegro, operator: /operator0/right, scene: bimanual}
  - file: config/graphs/parts/robot.yaml
    args: {robot_ns: /robot_left, robot: ur5_allegro_left, operator: /operator0/left, scene: bimanual}
  - file: config/graphs/parts/sim_scene.yaml
    args:
      duration: "${arg:duration}"
      scene: bimanual
      operators: [operator0/right, operator0/left]
      bag: "${arg:bag}"
      summary: "${arg:summary}"
      port: "${arg:port}"
      record_topics: [/operator0/cam0/hand_detection, /operator0/cam0/ground_truth, /operator0/right/operator_hand,
                      /operator0/left/operator_hand, /robot_right/hand_target, /robot_right/wrist_target,
                      /robot_right/joint_command, /robot_right/joint_states, /robot_left/hand_target,
                      /robot_left/wrist_target, /robot_left/joint_command, /robot_left/joint_states,
                      /scene/object_poses, /diagnostics]
