# Single RGB camera: a webcam through OpenCV (device index or /dev/videoN).
# Intrinsics from a ROS camera_info YAML (camera_info:=<file>), else a 60 deg FOV guess.
#   .venv/bin/anyteleop launch config/graphs/webcam_rgb.yaml device:=0
description: webcam (RGB) -> full teleoperation graph
args:
  duration: 0                   # s of demo once the pipeline is up (0 = until Ctrl-C)
  device: "0"
  camera_info: ""
  robot: ur5_allegro
  scene: relocate
  bag: "bags/demo_{stamp}"
  summary: results/demo_summary.json
  port: 7070
include:
  - file: config/graphs/parts/operator_camera.yaml
    args: {operator: /operator0, source: webcam, device: "${arg:device}", camera_info_file: "${arg:camera_info}",
           depth: false}
  - file: config/graphs/parts/robot.yaml
    args: {robot_ns: /robot0, robot: "${arg:robot}", operator: /operator0, scene: "${arg:scene}"}
  - file: config/graphs/parts/sim_scene.yaml
    args: {duration: "${arg:duration}", scene: "${arg:scene}", robots: ["robot0:${arg:robot}"], bag: "${arg:bag}", summary: "${arg:summary}", port: "${arg:port}"}
