# Collaborative teleoperation (the paper's collaborative mode), on one machine:
# two operator units (each a synthetic operator camera + detector + fusion, in
# its own namespace) and one central server: the shared handover scene with two
# robots, retargeting + motion per robot, one web viewer both operators open.
#
#   .venv/bin/anyteleop launch config/graphs/collaborative.yaml duration:=60
# On two machines: run the operator parts on the operator hosts and the rest on
# the server (same ROS_DOMAIN_ID; see README "Several machines").
description: two operators, two UR5 + Allegro robots, one shared handover scene
args:
  duration: 0                   # s of demo once the pipeline is up (0 = until Ctrl-C)
  bag: "bags/collab_{stamp}"
  summary: results/collab_summary.json
  port: 7070
include:
  - file: config/graphs/parts/operator_synthetic.yaml
    args: {operator: /operator0, motion: teleop_demo, hand: right, background: plain}
  - file: config/graphs/parts/operator_synthetic.yaml
    args: {operator: /operator1, motion: relocate, hand: right, background: office}
  - file: config/graphs/parts/robot.yaml
    args: {robot_ns: /robot0, robot: ur5_allegro, operator: /operator0, scene: handover}
  - file: config/graphs/parts/robot.yaml
    args: {robot_ns: /robot1, robot: ur5_allegro, operator: /operator1, scene: handover}
  - file: config/graphs/parts/sim_scene.yaml
    args:
      duration: "${arg:duration}"
      scene: handover
      operators: [operator0, operator1]
      bag: "${arg:bag}"
      summary: "${arg:summary}"
      port: "${arg:port}"
      record_topics: [/operator0/operator_hand, /operator1/operator_hand, /robot0/hand_target, /robot0/wrist_target,
                      /robot0/joint_command, /robot0/joint_states, /robot1/hand_target, /robot1/wrist_target,
                      /robot1/joint_command, /robot1/joint_states, /scene/object_poses, /scene/task_state,
                      /diagnostics]
