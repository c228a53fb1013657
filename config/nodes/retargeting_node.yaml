# Defaults of anyteleop_retargeting retargeting_node (docs/retargeting.md lists every parameter).
# Every value here is the node's declared default (its PARAMETERS table; test/test_parameters.py
# keeps them equal): a starting point to copy and change for a graph.
/**:
  ros__parameters:
    robot: ""                     # config/robots/<name>.yaml (its hand is retargeted) ...
    hand: ""                      # ... or a hand of robots/registry.yaml (exactly one of the two)
    config: ""                    # retargeting config; default: the hand's registry `retargeting:` entry
    urdf_dir: ""                  # for dex-retargeting configs: the folder their relative urdf_path starts from
    base_frame: ""                # default: <namespace>/<arm base_link> (robot) or <namespace>/<hand root> (hand)
    wrist_mode: relative          # relative (re-anchored when tracking resumes) | absolute
    operator_to_base_rpy: [-1.5707963267948966, 0.0, 1.5707963267948966]   # base x = -cam z, y = cam x, z = -cam y
    operator_offset: [0.4, 0.0, 0.4]     # absolute mode: base position of the operator frame origin (m)
    workspace_scale: 1.0                 # operator motion (m) -> robot motion (m)
    home_position: [0.4, 0.0, 0.4]       # relative mode: the target before the first anchor
    home_rpy: [0.0, 1.5707963267948966, 0.0]   # fingers along base +x, palm down
    reanchor_after_s: 2.0                # relative mode: a tracking gap shorter than this keeps the anchor ...
    reanchor_max_jump_m: 0.15            # ... when the catch-up it implies is at most this far
    reanchor_max_jump_deg: 30.0          # ... and this much rotation (else re-anchored: no jump)
    diagnostics_period: 1.0
