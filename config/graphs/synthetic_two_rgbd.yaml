# The synthetic operator seen by two RGB-D cameras 55 deg apart (rig "stereo"),
# fused with self-calibration (the motion starts with the spread-fingers pose).
description: synthetic operator (2 RGB-D cameras) -> fusion -> full teleoperation graph
args:
  duration: 0                   # s of demo once the pipeline is up (0 = until Ctrl-C)
  motion: teleop_demo
  robot: ur5_allegro
  scene: relocate
  bag: "bags/demo_{stamp}"
  summary: results/demo_summary.json
  port: 7070
nodes:
  - {name: synthetic_camera, package: anyteleop_detection, executable: synthetic_camera, namespace: /operator0,
     params_files: [config/nodes/synthetic_camera.yaml],
     parameters: {cameras: [cam0, cam1], rig: stereo, motion: "${arg:motion}", mode: cached}}
  - {name: cam0_detector, package: anyteleop_detection, executable: hand_detector, namespace: /operator0,
     params_files: [config/nodes/hand_detector.yaml], parameters: {camera_id: cam0, use_depth: true}}
  - {name: cam1_detector, package: anyteleop_detection, executable: hand_detector, namespace: /operator0,
     params_files: [config/nodes/hand_detector.yaml], parameters: {camera_id: cam1, use_depth: true}}
  - {name: fusion, package: anyteleop_fusion, executable: fusion_node, namespace: /operator0,
     params_files: [config/nodes/fusion_node.yaml], parameters: {cameras: [cam0, cam1]}}
include:
  - file: config/graphs/parts/robot.yaml
    args: {robot_ns: /robot0, robot: "${arg:robot}", operator: /operator0, scene: "${arg:scene}"}
  - file: config/graphs/parts/sim_scene.yaml
    args: {duration: "${arg:duration}", scene: "${arg:scene}", robots: ["robot0:${arg:robot}"], bag: "${arg:bag}", summary: "${arg:summary}", port: "${arg:port}"}
