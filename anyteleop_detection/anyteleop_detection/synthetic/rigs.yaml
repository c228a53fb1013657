# Camera rigs of the synthetic operator (anyteleop_detection.synthetic.camera).
# World frame: z up, metres. The operator's hand works around (0, 0, 0.30);
# the reference camera cam0 looks at it from the front (-y side).
# Each camera: intrinsics {width, height, f | fx, fy, cx, cy} (default 640x480, f 600,
# centred) and position + look_at (+ up) or pose {xyz, rpy} (the optical frame: x right,
# y down, z forward); depth: RGB-D or not (default true).
rigs:
  front:            # one RGB-D camera, hand ~0.35-0.65 m away
    cameras:
      cam0: {position: [0.0, -0.50, 0.42], look_at: [0.0, 0.0, 0.30]}
  front_near:       # closer: hand ~0.30-0.50 m
    cameras:
      cam0: {position: [0.0, -0.40, 0.36], look_at: [0.0, 0.0, 0.30]}
  front_far:        # farther: hand ~0.6-0.85 m
    cameras:
      cam0: {position: [0.0, -0.72, 0.50], look_at: [0.0, 0.0, 0.30]}
  stereo:           # front camera + a side camera 55 deg apart (multi-camera fusion)
    cameras:
      cam0: {position: [0.0, -0.50, 0.42], look_at: [0.0, 0.0, 0.30]}
      cam1: {position: [0.42, -0.30, 0.40], look_at: [0.0, 0.0, 0.30]}
  triple:           # front, right and left cameras
    cameras:
      cam0: {position: [0.0, -0.50, 0.42], look_at: [0.0, 0.0, 0.30]}
      cam1: {position: [0.45, -0.25, 0.38], look_at: [0.0, 0.0, 0.30]}
      cam2: {position: [-0.45, -0.25, 0.38], look_at: [0.0, 0.0, 0.30]}
