# Defaults of anyteleop_detection synthetic_camera (docs/synthetic.md). The rig, its
# camera list and the hand belong to the graph; these are the node-level defaults.
# Every value here is the node's declared default (its PARAMETERS table; test/test_parameters.py
# keeps them equal): a starting point to copy and change for a graph.
/**:
  ros__parameters:
    rig: front                   # synthetic/rigs.yaml name, or a rig YAML path ('file.yaml[:name]')
    motion: teleop_demo          # synthetic/motions.yaml name, or a motion YAML path
    handedness: right            # right | left | both (bimanual: the right hand does `motion`, the left `left_motion`)
    left_motion: ""              # both: the left hand's motion ("" = `motion`, mirrored)
    hand_spacing_m: 0.3          # both: distance between the hands' workspace centres along world x
    hand_scale: 1.0              # 1.0 = wrist to middle fingertip 17.9 cm
    skin: light                  # light | medium | dark
    sleeve: navy                 # navy | grey | black | red
    background: plain            # plain | office | checker | noise
    background_seed: 0
    background_depth_m: 1.6      # the wall's depth in the depth image (0 = no return)
    noise_sigma: 2.0             # sensor noise, 8-bit levels
    rate: 30.0                   # Hz
    mode: cached                 # cached: render the motion once (progress bar), play back; live: render each frame
    cache_dir: ""                # "" = ~/.cache/anyteleop/synthetic/frames ($ANYTELEOP_CACHE)
    decoded_playback: true       # cached: frames kept decoded (memory-mapped, 1.5 MB per RGB-D frame) after one loop
    pacing: realtime             # realtime | lockstep (next frame when every camera's hand_detection arrived)
    lockstep_timeout_s: 2.0
    lockstep_connect_s: 30.0
    time_scale: 1.0
    start_time: 0.0
    loop: true
    exit_at_end: false
    publish_depth: true
    frame_id_prefix: ""          # "" = the namespace: <ns>/<camera>_optical_frame
