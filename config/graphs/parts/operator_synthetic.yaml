# One operator unit on the synthetic operator with ONE camera (cam0):
# synthetic_camera -> hand_detector -> fusion (pass-through for one camera).
# hand: both = bimanual (both hands in the images, a detection per hand per frame): then
# fusion: false, and one parts/hand_fusion.yaml per hand (config/graphs/bimanual.yaml).
args:
  operator: /operator0
  rig: front
  motion: teleop_demo            # the hand's motion (with hand: both, the right hand's)
  left_motion: ""                # hand: both: the left hand's motion ("" = motion, mirrored)
  hand_spacing_m: 0.3            # hand: both: distance between the hands along world x
  hand: right                    # right | left | both
  fusion: true                   # the operator's fusion node (false: the graph adds its own)
  background: plain
  depth: true                    # RGB-D (true) or RGB only (false)
  hand_scale: 1.0
  model: full                    # MediaPipe hand model: full | lite (faster, less accurate)
  camera_nice: 0                 # niceness of the synthetic camera (it stands in for camera hardware)
  nice: 0                        # niceness of the detector and the fusion node (docs/launcher.md)
  cpus: []                       # the CPUs camera, detector and fusion may run on ([] = all; docs/launcher.md)
  container: ""                  # "" = camera, detector and fusion each in its own process; a name = all
                                 #   three in one container process of that name
nodes:
  - name: synthetic_camera
    package: anyteleop_detection
    executable: synthetic_camera
    namespace: "${arg:operator}"
    container: "${arg:container}"
    cpus: "${arg:cpus}"
    params_files: [config/nodes/synthetic_camera.yaml]
    parameters: {cameras: [cam0], rig: "${arg:rig}", motion: "${arg:motion}", handedness: "${arg:hand}",
                 background: "${arg:background}", mode: cached, publish_depth: "${arg:depth}",
                 hand_scale: "${arg:hand_scale}", left_motion: "${arg:left_motion}",
                 hand_spacing_m: "${arg:hand_spacing_m}"}
    nice: "${arg:camera_nice}"
  - name: cam0_detector
    package: anyteleop_detection
    executable: hand_detector
    namespace: "${arg:operator}"
    container: "${arg:container}"
    cpus: "${arg:cpus}"
    nice: "${arg:nice}"
    params_files: [config/nodes/hand_detector.yaml]
    parameters: {camera_id: cam0, hands: "${arg:hand}", use_depth: "${arg:depth}", image_queue_depth: 1,
                 model: "${arg:model}"}
  - name: fusion
    package: anyteleop_fusion
    executable: fusion_node
    namespace: "${arg:operator}"
    container: "${arg:container}"
    cpus: "${arg:cpus}"
    nice: "${arg:nice}"
    params_files: [config/nodes/fusion_node.yaml]
    parameters: {cameras: [cam0]}
    enabled: "${arg:fusion}"
