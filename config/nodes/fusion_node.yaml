# Defaults of anyteleop_fusion fusion_node (docs/fusion.md). The camera list
# (`cameras`, reference camera first) belongs to the graph, not here.
# Every value here is the node's declared default (its PARAMETERS table; test/test_parameters.py
# keeps them equal): a starting point to copy and change for a graph.
/**:
  ros__parameters:
    handedness: ""                   # "" = every detection; right / left = only that hand's (bimanual)
    pairing_tolerance_s: 0.02        # capture-time difference fused together (< half a 30 Hz frame)
    max_wait_s: 0.1                  # wait for a missing camera at most this long after a frame's first detection
    camera_timeout_s: 1.0            # silent camera dropped from pairing/selection; back with its next detection
    max_stamp_age_s: 1.0             # reject detections captured longer ago
    max_stamp_future_s: 0.05         # reject detections stamped in the future
    calibration_file: ""             # e.g. calibration/operator0.yaml ("" = do not save/load)
    load_calibration: false
    save_calibration: true
    calibration_frames: 50           # as in the AnyTeleop paper
    calibration_min_inlier_fraction: 0.5
    calibration_outlier_floor_deg: 3.0
    calibration_outlier_k: 2.5
    shape_min_scale: 0.03
    shape_scale_k: 3.0
    switch_margin: 0.2
    switch_hold_frames: 5
    switch_immediate_margin: 0.4
    min_confidence: 0.0
    orientation_gain: 0.15
    position_gain: 0.15
    pull_gate_deg: 15.0
    pull_gate_m: 0.01
