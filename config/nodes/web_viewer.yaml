# Defaults of anyteleop_web web_viewer (docs/web.md). Which robots and
# operators a setup has belongs to the graph file (parameters robots,
# operators, scene_file, base_poses), not here.
# Every value here is the node's declared default (its PARAMETERS table; test/test_parameters.py
# keeps them equal): a starting point to copy and change for a graph.
/**:
  ros__parameters:
    # Loopback only. Setting host to a LAN address or 0.0.0.0 lets anyone who
    # can reach it watch the cameras and the scene and start/stop/reset
    # episodes: read docs/web.md "Remote access" first (access_token, SSH tunnel).
    host: "127.0.0.1"
    port: 7070                    # 0 = any free port (the URL is logged)
    access_token: ""              # if set, open the URL once with ?token=<it>
    update_rate_hz: 60.0          # scene updates to the browsers (>= 30 Hz target)
    preview_rate_hz: 10.0         # MJPEG frames per second per browser, at most
    stale_timeout_s: 2.0          # robot without joint states -> red marker, last pose kept
    hand_timeout_s: 0.5           # hand skeleton hidden after this long without OperatorHand
    target_timeout_s: 1.0         # wrist target triad hidden after this long
    module_stale_s: 3.0           # module row greyed after this long without /diagnostics
    discover: true                # find operators and preview cameras from the topic list
    hide_axes: false
    mesh_simplify_m: 0.003        # robot meshes merged on a 3 mm grid (123k -> 40k triangles for UR5 + Allegro); 0 = full
    nice: 10                      # the viewer yields the CPU to the control loop (0 = normal priority)
    show_workspaces: true         # robot config motion.workspace as a translucent box
    operate_operator: ""          # the browser operator (/operate page, docs/web.md) drives this operator; "" = off
    operate_hfov_deg: 60.0        # the browser camera's horizontal field of view (its RGB-only wrist pose)
