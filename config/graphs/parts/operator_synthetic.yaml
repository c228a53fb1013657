# One operator unit on the synthetic operator with ONE camera (cam0):
# synthetic_camera -> hand_detector -> fusion (pass-through for one camera).
args:
  operator: /operator0
  rig: front
  motion: teleop_demo
  hand: right
  background: plain
  depth: true                    # RGB-D (true) or RGB only (false)
  hand_scale: 1.0
  model: full                    # MediaPipe hand model: full | lite (faster, less accurate)
  camera_nice: 0                 # niceness of the synthetic camera (it stands in for camera hardware)
nodes:
  - name: synthetic_camera
    package: anyteleop_detection
    executable: synthetic_camera
    namespace: "${arg:operator}"
    params_files: [config/nodes/synthetic_camera.yaml]
    parameters: {cameras: [cam0], rig: "${arg:rig}", motion: "${arg:motion}", handedness: "${arg:hand}",
                 background: "${arg:background}", mode: cached, publish_depth: "${arg:depth}",
                 hand_scale: "${arg:hand_scale}"}
    nice: "${arg:camera_nice}"
  - name: cam0_detector
    package: anyteleop_detection
    executable: hand_detector
    namespace: "${arg:operator}"
    params_files: [config/nodes/hand_detector.yaml]
    parameters: {camera_id: cam0, hands: "${arg:hand}", use_depth: "${arg:depth}", image_queue_depth: 1,
                 model: "${arg:model}"}
  - name: fusion
    package: anyteleop_fusion
    executable: fusion_node
    namespace: "${arg:operator}"
    params_files: [config/nodes/fusion_node.yaml]
    parameters: {cameras: [cam0]}
