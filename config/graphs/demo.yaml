# The graph `make demo` runs: the whole teleoperation pipeline on the embedded
# default input, the synthetic operator (a rendered hand seen by one RGB-D camera).
#
#   synthetic_camera -> hand_detector -> fusion -> retargeting -> motion (120 Hz)
#     -> sim_bridge (pybullet, relocate task) -> web_viewer ; recorder ; monitor
#
#   .venv/bin/anyteleop launch config/graphs/demo.yaml --duration 60 [robot:=xarm7_allegro] [scene:=relocate]
# The real hand video instead of the synthetic operator: config/graphs/demo_video.yaml.
description: full teleoperation graph on the synthetic operator (1 RGB-D camera), UR5 + Allegro, relocate
args:
  robot: ur5_allegro
  scene: relocate
  motion: teleop_demo
  hand: right
  background: plain
  bag: "bags/demo_{stamp}"
  summary: results/demo_summary.json
  port: 7070
nodes:
  # --- operator unit /operator0 ---------------------------------------------
  - name: synthetic_camera
    package: anyteleop_detection
    executable: synthetic_camera
    namespace: /operator0
    params_files: [config/nodes/synthetic_camera.yaml]
    parameters: {cameras: [cam0], rig: front, motion: "${arg:motion}", handedness: "${arg:hand}",
                 background: "${arg:background}", mode: cached}
  - name: cam0_detector
    package: anyteleop_detection
    executable: hand_detector
    namespace: /operator0
    params_files: [config/nodes/hand_detector.yaml]
    parameters: {camera_id: cam0, hands: "${arg:hand}", use_depth: true}
  - name: fusion
    package: anyteleop_fusion
    executable: fusion_node
    namespace: /operator0
    params_files: [config/nodes/fusion_node.yaml]
    parameters: {cameras: [cam0]}
  # --- robot /robot0 ------------------------------------------------------------
  - name: retargeting
    package: anyteleop_retargeting
    executable: retargeting_node
    namespace: /robot0
    params_files: [config/nodes/retargeting_node.yaml]
    parameters: {robot: "${arg:robot}"}
    remappings: {operator_hand: /operator0/operator_hand}
  - name: motion
    package: anyteleop_motion
    executable: motion_node
    namespace: /robot0
    params_files: [config/nodes/motion_node.yaml]
    parameters: {robot: "${arg:robot}"}
  # --- the shared scene -----------------------------------------------------------
  - name: sim
    package: anyteleop_sim_bridge
    executable: sim_bridge
    params_files: [config/nodes/sim_bridge.yaml]
    parameters: {scene: "${arg:scene}"}
  - name: web_viewer
    package: anyteleop_web
    executable: web_viewer
    params_files: [config/nodes/web_viewer.yaml]
    parameters: {scene_file: "config/scenes/${arg:scene}.yaml", operators: [operator0], port: "${arg:port}"}
  - name: recorder
    package: anyteleop_bringup
    executable: recorder
    parameters:
      output: "${arg:bag}"
      topics: [/operator0/cam0/hand_detection, /operator0/cam0/ground_truth, /operator0/operator_hand,
               /robot0/hand_target, /robot0/wrist_target, /robot0/joint_command, /robot0/joint_states,
               /scene/object_poses, /scene/task_state, /diagnostics]
  - name: monitor
    package: anyteleop_bringup
    executable: monitor
    parameters: {summary_path: "${arg:summary}", status_period: 2.0,
                 banner: "web viewer: http://127.0.0.1:${arg:port}/"}
