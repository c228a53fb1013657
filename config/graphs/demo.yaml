# The graph `make demo` runs: the whole teleoperation pipeline on the embedded
# default input, the synthetic operator (a rendered hand seen by one RGB-D camera).
#
#   synthetic_camera -> hand_detector -> fusion -> retargeting -> motion (120 Hz)
#     -> sim_bridge (pybullet, relocate task) -> web_viewer ; recorder ; monitor
#
#   .venv/bin/anyteleop launch config/graphs/demo.yaml duration:=60 [motion:=relocate] [hand:=left]
# Other inputs: demo_video.yaml (the real hand video), synthetic_rgb.yaml, synthetic_two_rgbd.yaml,
# webcam_rgb.yaml, realsense_rgbd.yaml, realsense_two_rgbd.yaml; two operators: collaborative.yaml.
description: full teleoperation graph on the synthetic operator (1 RGB-D camera), UR5 + Allegro, relocate
args:
  duration: 0                   # s of demo once the pipeline is up (0 = until Ctrl-C)
  robot: ur5_allegro
  motion: teleop_demo
  hand: right
  background: plain
  model: lite                   # MediaPipe hand model: lite (default here: as accurate as full on the
                                #   synthetic operator, ~5 ms faster; docs/detection.md) | full
  scene: relocate
  sim_nice: 0                   # niceness of the simulator and of the synthetic camera (stand-ins for
  camera_nice: 0                #   the robot's and the camera's own hardware)
  # scheduling (measured: docs/launcher.md "Scheduling"; what the kernel refuses is a launcher warning):
  operator_cpus: [0]             # the operator unit (camera, detector, fusion) on CPU 0, the robot side
  robot_cpus: [1]                #   (retargeting, motion, sim) on CPU 1, the rest anywhere; [] = all CPUs
  teleop_nice: -5                # detector, fusion, retargeting, motion above the rest (needs CAP_SYS_NICE)
  viewer_nice: 10                # the web viewer below them: added to its own renice (its `nice` parameter,
                                 #   10), so it runs at 19, below the recorder and the monitor (10)
  operator_unit: ""              # composition: a container name for camera + detector + fusion ("" = own
  robot_unit: ""                 #   processes), and for retargeting + motion (docs: README "Graphs")
  bag: "bags/demo_{stamp}"
  summary: results/demo_summary.json
  port: 7070
  viewer_host: 127.0.0.1
include:
  - file: config/graphs/parts/operator_synthetic.yaml
    args: {operator: /operator0, motion: "${arg:motion}", hand: "${arg:hand}", background: "${arg:background}",
           depth: true, model: "${arg:model}", camera_nice: "${arg:camera_nice}",
           container: "${arg:operator_unit}", cpus: "${arg:operator_cpus}", nice: "${arg:teleop_nice}"}
  - file: config/graphs/parts/robot.yaml
    args: {robot_ns: /robot0, robot: "${arg:robot}", operator: /operator0, scene: "${arg:scene}",
           container: "${arg:robot_unit}", cpus: "${arg:robot_cpus}", nice: "${arg:teleop_nice}"}
  - file: config/graphs/parts/sim_scene.yaml
    args: {duration: "${arg:duration}", scene: "${arg:scene}", robots: ["robot0:${arg:robot}"], bag: "${arg:bag}", summary: "${arg:summary}", port: "${arg:port}", viewer_host: "${arg:viewer_host}",
           sim_nice: "${arg:sim_nice}", sim_cpus: "${arg:robot_cpus}", viewer_nice: "${arg:viewer_nice}",
           record_topics: [/operator0/cam0/hand_detection, /operator0/cam0/ground_truth, /operator0/operator_hand,
                           /robot0/hand_target, /robot0/wrist_target, /robot0/joint_command, /robot0/joint_states,
                           /scene/object_poses, /scene/task_state, /diagnostics]}
