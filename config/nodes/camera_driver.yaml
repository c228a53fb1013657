# Defaults of anyteleop_detection camera_driver (docs/detection.md). The source
# itself (source, video_path / image_dir / device / serial) belongs to the graph.
# Every value here is the node's declared default (its PARAMETERS table; test/test_parameters.py
# keeps them equal): a starting point to copy and change for a graph.
/**:
  ros__parameters:
    camera_id: cam0
    frame_id: ""              # "" = <namespace>/<camera_id>_optical_frame
    loop: true
    pace: realtime            # realtime | max | consumer (files; live devices pace themselves)
    rate: 0.0                 # Hz; 0 = the file's / device's rate
    width: 0                  # capture size (webcam, realsense) / output size (files); 0 = native
    height: 0
    enable_depth: true        # realsense aligned depth (16UC1 mm)
    camera_info_file: ""      # ROS camera_info YAML; "" = device intrinsics or the FOV guess
    fov_deg: 60.0             # horizontal FOV guess (logged as a guess)
    max_frames: 0
    exit_at_end: false
    wait_for_subscribers: 0   # start only once this many readers subscribe to color/image_raw and camera_info
