# Two RGB-D cameras (RealSense, by serial number), fused without extrinsic
# calibration: spread the fingers for the first 50 frames (self-calibration).
#   .venv/bin/anyteleop launch config/graphs/realsense_two_rgbd.yaml serial0:=<n> serial1:=<n>
description: two RealSense (RGB-D) -> fusion -> full teleoperation graph
args:
  duration: 0                   # s of demo once the pipeline is up (0 = until Ctrl-C)
  serial0: ""
  serial1: ""
  calibration_file: calibration/operator0.yaml
  hand_calibration_file: calibration/operator0_hand.yaml   # the operator's palm length and shape (detectors)
  robot: ur5_allegro
  scene: relocate
  bag: "bags/demo_{stamp}"
  summary: results/demo_summary.json
  port: 7070
nodes:
  - {name: cam0_driver, package: anyteleop_detection, executable: camera_driver, namespace: /operator0,
     params_files: [config/nodes/camera_driver.yaml],
     parameters: {camera_id: cam0, source: realsense, serial: "${arg:serial0}"}}
  - {name: cam1_driver, package: anyteleop_detection, executable: camera_driver, namespace: /operator0,
     params_files: [config/nodes/camera_driver.yaml],
     parameters: {camera_id: cam1, source: realsense, serial: "${arg:serial1}"}}
  - {name: cam0_detector, package: anyteleop_detection, executable: hand_detector, namespace: /operator0,
     params_files: [config/nodes/hand_detector.yaml],
     parameters: {camera_id: cam0, use_depth: true, hand_calibration_file: "${arg:hand_calibration_file}"}}
  - {name: cam1_detector, package: anyteleop_detection, executable: hand_detector, namespace: /operator0,
     params_files: [config/nodes/hand_detector.yaml],
     parameters: {camera_id: cam1, use_depth: true, hand_calibration_file: "${arg:hand_calibration_file}"}}
  - {name: fusion, package: anyteleop_fusion, executable: fusion_node, namespace: /operator0,
     params_files: [config/nodes/fusion_node.yaml],
     parameters: {cameras: [cam0, cam1], calibration_file: "${arg:calibration_file}"}}
include:
  - file: config/graphs/parts/robot.yaml
    args: {robot_ns: /robot0, robot: "${arg:robot}", operator: /operator0, scene: "${arg:scene}"}
  - file: config/graphs/parts/sim_scene.yaml
    args: {duration: "${arg:duration}", scene: "${arg:scene}", robots: ["robot0:${arg:robot}"], bag: "${arg:bag}", summary: "${arg:summary}", port: "${arg:port}"}
