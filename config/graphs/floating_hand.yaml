# The paper's floating-hand variant: the Allegro hand on a free 6-DOF wrist (no
# arm) in the relocate scene, on the synthetic operator (1 RGB-D camera).
description: synthetic operator -> floating Allegro hand (6-DOF wrist), relocate
args:
  duration: 0                   # s of demo once the pipeline is up (0 = until Ctrl-C)
  motion: teleop_demo
  bag: "bags/floating_{stamp}"
  summary: results/floating_summary.json
  port: 7070
include:
  - file: config/graphs/parts/operator_synthetic.yaml
    args: {operator: /operator0, motion: "${arg:motion}"}
  - file: config/graphs/parts/robot.yaml
    args: {robot_ns: /robot0, robot: floating_allegro, operator: /operator0, scene: relocate_floating}
  - file: config/graphs/parts/sim_scene.yaml
    args: {duration: "${arg:duration}", scene: relocate_floating, bag: "${arg:bag}", summary: "${arg:summary}", port: "${arg:port}"}
