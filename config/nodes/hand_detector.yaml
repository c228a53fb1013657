# Defaults of anyteleop_detection hand_detector (docs/detection.md).
# Every value here is the node's declared default (its PARAMETERS table; test/test_parameters.py
# keeps them equal): a starting point to copy and change for a graph.
/**:
  ros__parameters:
    camera_id: cam0
    model: full                   # full | lite (MediaPipe model complexity 1 / 0)
    hands: right                  # right | left | both | any
    max_num_hands: 0              # 0 = 1 (2 for both)
    min_detection_confidence: 0.5
    min_tracking_confidence: 0.2
    redetect_on_loss: true        # a frame where tracking lost a hand also goes through palm detection
    image_mirrored: false         # true for a selfie-mirrored stream
    use_depth: false              # subscribe <camera>/aligned_depth_to_color/image_raw
    depth_wait_s: 0.05
    depth_window_radius: 2
    depth_min_m: 0.1
    depth_max_m: 3.0
    depth_tolerance_m: 0.02
    depth_outlier_m: 0.015
    pnp_refine: true
    palm_length_m: 0.0            # the operator's palm length (m); 0 = not known (estimated with depth)
    palm_template: [0.0]          # the operator's palm shape (18 numbers); [0.0] = not known
    estimate_hand_size: true
    palm_gate_deg: 25.0           # RGB-D: palm fit rotation used within this of the all-keypoint fit (deg)
    hand_calibration_file: ""     # e.g. calibration/operator0_hand.yaml, next to the fusion's calibration_file
    load_hand_calibration: true
    save_hand_calibration: true
    filter_pose: true             # One Euro + velocity lead on wrist pose and keypoints
    max_image_speed: 40.0         # palm lengths per second; faster = implausible jump -> re-acquired
    max_speed_mps: 5.0            # RGB-D wrist speed; faster = implausible jump -> re-acquired
    max_gap_s: 0.5                # frame gap that re-acquires
    reacquire_frames: 1
    image_qos: reliable           # reliable | best_effort (match an external driver's publisher)
    image_queue_depth: 2          # images queued while the detector is busy; 1 = always the newest frame
    max_image_pixels: 16777216    # 4096 x 4096; larger images are rejected (image_too_large)
    preview_rate: 10.0            # Hz (0 = off); encoded only while someone subscribes
    preview_max_width: 640
    preview_jpeg_quality: 70
    capture: false                # true: own the camera in-process (camera_driver source parameters)
    publish_images: true          # capture mode: still publish <camera>/color/* for the viewer/recorder
    wait_for_subscribers: 0       # capture mode: start once this many readers take hand_detection
