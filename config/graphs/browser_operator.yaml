# The browser operator: nothing on the operator's side but a browser and a webcam. The viewer's /operate page
# tracks the hand in the browser (MediaPipe Hands for the browser, docs/web.md) and the viewer publishes
# /operator0/browser/hand_detection; fusion, retargeting, motion and the sim run as for a camera.
#   .venv/bin/anyteleop launch config/graphs/browser_operator.yaml      then open http://127.0.0.1:7070/operate
# (a remote operator: SSH tunnel to port 7070 and the same URL on their computer; docs/web.md)
description: browser camera (the viewer's /operate page) -> full teleoperation graph
args:
  duration: 0                   # s of demo once the pipeline is up (0 = until Ctrl-C)
  robot: ur5_allegro
  scene: relocate
  bag: "bags/demo_{stamp}"
  summary: results/demo_summary.json
  port: 7070
nodes:
  - name: fusion
    package: anyteleop_fusion
    executable: fusion_node
    namespace: /operator0
    params_files: [config/nodes/fusion_node.yaml]
    parameters: {cameras: [browser]}
include:
  - file: config/graphs/parts/robot.yaml
    args: {robot_ns: /robot0, robot: "${arg:robot}", operator: /operator0, scene: "${arg:scene}"}
  - file: config/graphs/parts/sim_scene.yaml
    args: {duration: "${arg:duration}", scene: "${arg:scene}", robots: ["robot0:${arg:robot}"], bag: "${arg:bag}",
           summary: "${arg:summary}", port: "${arg:port}", operate_operator: operator0,
           record_topics: [/operator0/browser/hand_detection, /operator0/operator_hand, /robot0/hand_target,
                           /robot0/wrist_target, /robot0/joint_command, /robot0/joint_states,
                           /scene/object_poses, /scene/task_state, /diagnostics]}
