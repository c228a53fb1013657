# The synthetic operator seen by two RGB-D cameras 55 deg apart (rig "stereo"), one detector per
# camera, and the fusion node (its self-calibration uses the spread-fingers start of the motion).
#   .venv/bin/anyteleop launch config/graphs/synthetic_stereo.yaml [hand:=left] [mode:=live]
# First run: renders 2 x 826 frames into the cache (a few minutes), then plays back at 30 Hz.
description: synthetic operator (2 cameras) -> 2 hand detectors -> fusion
args:
  hand: right
  motion: teleop_demo
  background: office
  mode: cached
nodes:
  - name: synthetic_camera
    package: anyteleop_detection
    executable: synthetic_camera
    namespace: /operator0
    params_files: [config/nodes/synthetic_camera.yaml]
    parameters: {rig: stereo, cameras: [cam0, cam1], motion: "${arg:motion}", handedness: "${arg:hand}",
                 background: "${arg:background}", mode: "${arg:mode}"}
  - name: cam0_detector
    package: anyteleop_detection
    executable: hand_detector
    namespace: /operator0
    parameters: {camera_id: cam0, hands: "${arg:hand}", use_depth: true}
  - name: cam1_detector
    package: anyteleop_detection
    executable: hand_detector
    namespace: /operator0
    parameters: {camera_id: cam1, hands: "${arg:hand}", use_depth: true}
  - name: fusion_node
    package: anyteleop_fusion
    executable: fusion_node
    namespace: /operator0
    params_files: [config/nodes/fusion_node.yaml]
    parameters: {cameras: [cam0, cam1]}
