# The synthetic operator seen by one RGB camera (no depth): wrist pose from RGB only.
description: synthetic operator (1 RGB camera) -> full teleoperation graph
args:
  duration: 0                   # s of demo once the pipeline is up (0 = until Ctrl-C)
  motion: teleop_demo
  robot: ur5_allegro
  scene: relocate
  bag: "bags/demo_{stamp}"
  summary: results/demo_summary.json
  port: 7070
include:
  - file: config/graphs/parts/operator_synthetic.yaml
    args: {operator: /operator0, motion: "${arg:motion}", depth: false}
  - file: config/graphs/parts/robot.yaml
    args: {robot_ns: /robot0, robot: "${arg:robot}", operator: /operator0, scene: "${arg:scene}"}
  - file: config/graphs/parts/sim_scene.yaml
    args: {duration: "${arg:duration}", scene: "${arg:scene}", robots: ["robot0:${arg:robot}"], bag: "${arg:bag}", summary: "${arg:summary}", port: "${arg:port}"}
