# Camera driver on the shared real video -> hand detector, one operator, one
# camera (docs/detection.md). `anyteleop launch config/graphs/detection_video.yaml`
# Override: video:=<file> width:=1280 height:=720 model:=lite
description: camera_driver (video file) -> hand_detector
args:
  video: ${shared_data}/human_hand_video.mp4
  width: 640
  height: 480
  model: full
nodes:
  - name: cam0_driver
    package: anyteleop_detection
    executable: camera_driver
    namespace: /operator0
    params_files: [config/nodes/camera_driver.yaml]
    parameters: {camera_id: cam0, source: video, video_path: "${arg:video}", width: "${arg:width}",
                 height: "${arg:height}"}
  - name: cam0_detector
    package: anyteleop_detection
    executable: hand_detector
    namespace: /operator0
    params_files: [config/nodes/hand_detector.yaml]
    parameters: {camera_id: cam0, model: "${arg:model}"}
