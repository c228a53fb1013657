# The synthetic operator feeding the hand detector: one RGB-D camera, separate processes.
#   .venv/bin/anyteleop launch config/graphs/synthetic_detection.yaml [hand:=left] [background:=office]
# The first run renders the motion into ~/.cache/anyteleop/synthetic (about 1-2 min, progress bar),
# later runs play it back at 30 Hz at once. Ground truth: /operator0/cam0/ground_truth.
description: synthetic operator -> hand detector (1 RGB-D camera)
args:
  hand: right
  motion: teleop_demo
  background: plain
  rig: front
  mode: cached
nodes:
  - name: synthetic_camera
    package: anyteleop_detection
    executable: synthetic_camera
    namespace: /operator0
    params_files: [config/nodes/synthetic_camera.yaml]
    parameters: {cameras: [cam0], rig: "${arg:rig}", motion: "${arg:motion}", handedness: "${arg:hand}",
                 background: "${arg:background}", mode: "${arg:mode}"}
  - name: cam0_detector
    package: anyteleop_detection
    executable: hand_detector
    namespace: /operator0
    parameters: {camera_id: cam0, hands: "${arg:hand}", use_depth: true}
