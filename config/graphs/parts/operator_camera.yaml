# One operator unit on a real camera (one camera, cam0): camera_driver ->
# hand_detector -> fusion. source: video | images | webcam | realsense.
args:
  operator: /operator0
  source: webcam
  video_path: ""
  device: "0"
  serial: ""
  depth: false
  hand: right
  width: 640
  height: 480
  camera_info_file: ""
nodes:
  - name: cam0_driver
    package: anyteleop_detection
    executable: camera_driver
    namespace: "${arg:operator}"
    params_files: [config/nodes/camera_driver.yaml]
    parameters: {camera_id: cam0, source: "${arg:source}", video_path: "${arg:video_path}", device: "${arg:device}",
                 serial: "${arg:serial}", width: "${arg:width}", height: "${arg:height}",
                 enable_depth: "${arg:depth}", camera_info_file: "${arg:camera_info_file}"}
  - name: cam0_detector
    package: anyteleop_detection
    executable: hand_detector
    namespace: "${arg:operator}"
    params_files: [config/nodes/hand_detector.yaml]
    parameters: {camera_id: cam0, hands: "${arg:hand}", use_depth: "${arg:depth}", image_queue_depth: 1}
  - name: fusion
    package: anyteleop_fusion
    executable: fusion_node
    namespace: "${arg:operator}"
    params_files: [config/nodes/fusion_node.yaml]
    parameters: {cameras: [cam0]}
