# Single RGB-D camera: an Intel RealSense (pyrealsense2), colour + depth aligned
# to colour, intrinsics from the device. serial:=<number> selects one camera.
description: RealSense (RGB-D) -> full teleoperation graph
args:
  duration: 0                   # s of demo once the pipeline is up (0 = until Ctrl-C)
  serial: ""
  robot: ur5_allegro
  scene: relocate
  bag: "bags/demo_{stamp}"
  summary: results/demo_summary.json
  port: 7070
include:
  - file: config/graphs/parts/operator_camera.yaml
    args: {operator: /operator0, source: realsense, serial: "${arg:serial}", depth: true}
  - file: config/graphs/parts/robot.yaml
    args: {robot_ns: /robot0, robot: "${arg:robot}", operator: /operator0, scene: "${arg:scene}"}
  - file: config/graphs/parts/sim_scene.yaml
    args: {duration: "${arg:duration}", scene: "${arg:scene}", robots: ["robot0:${arg:robot}"], bag: "${arg:bag}", summary: "${arg:summary}", port: "${arg:port}"}
