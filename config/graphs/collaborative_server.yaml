# The central server of the collaborative setup: the shared handover scene, two
# robots (retargeting + motion each), the web viewer, recorder and monitor. The
# operator units (collaborative_operator.yaml) run elsewhere.
description: collaborative server (scene, two robots, viewer, recorder)
args:
  duration: 0                   # s of demo once the pipeline is up (0 = until Ctrl-C)
  bag: "bags/collab_{stamp}"
  summary: results/collab_summary.json
  port: 7070
  viewer_host: 127.0.0.1
include:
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
      viewer_host: "${arg:viewer_host}"
      record_topics: [/operator0/operator_hand, /operator1/operator_hand, /robot0/hand_target, /robot0/wrist_target,
                      /robot0/joint_command, /robot0/joint_states, /robot1/hand_target, /robot1/wrist_target,
                      /robot1/joint_command, /robot1/joint_states, /scene/object_poses, /scene/task_state,
                      /diagnostics]
