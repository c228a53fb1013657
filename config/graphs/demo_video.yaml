# The full graph on the real hand video (../shared/data/human_hand_video.mp4, one
# unmirrored RGB camera, a right hand): wrist pose from RGB only.
#   .venv/bin/anyteleop launch config/graphs/demo_video.yaml [video:=<file>]
description: full teleoperation graph on a video file (RGB only), UR5 + Allegro, relocate
args:
  duration: 0                   # s of demo once the pipeline is up (0 = until Ctrl-C)
  video: ${shared_data}/human_hand_video.mp4
  robot: ur5_allegro
  scene: relocate
  bag: "bags/demo_{stamp}"
  summary: results/demo_summary.json
  port: 7070
include:
  - file: config/graphs/parts/operator_camera.yaml
    args: {operator: /operator0, source: video, video_path: "${arg:video}", depth: false}
  - file: config/graphs/parts/robot.yaml
    args: {robot_ns: /robot0, robot: "${arg:robot}", operator: /operator0, scene: "${arg:scene}"}
  - file: config/graphs/parts/sim_scene.yaml
    args: {duration: "${arg:duration}", scene: "${arg:scene}", robots: ["robot0:${arg:robot}"], bag: "${arg:bag}", summary: "${arg:summary}", port: "${arg:port}"}
