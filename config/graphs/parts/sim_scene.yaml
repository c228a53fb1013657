# The shared scene part: pybullet simulation of a task scene, the web viewer,
# the demo recorder and the monitor (live status line, profile at the end).
args:
  scene: relocate                 # config/scenes/<name>.yaml
  robots: [""]                    # robot overrides "<robot name>:<robot config>"; [""] = the scene's robots
  operators: [operator0]          # operator namespaces the viewer shows
  record_topics: [/operator0/cam0/hand_detection, /operator0/operator_hand, /robot0/hand_target,
                  /robot0/wrist_target, /robot0/joint_command, /robot0/joint_states,
                  /scene/object_poses, /scene/task_state, /diagnostics]
  bag: "bags/demo_{stamp}"
  summary: results/demo_summary.json
  port: 7070
  viewer_host: 127.0.0.1        # 0.0.0.0 only inside a container whose port is published on loopback
  operate_operator: ""            # the viewer's /operate page drives this operator ("" = no /operate page)
  seed: 0
  duration: 0                     # s of demo once the pipeline is up (0 = until stopped); then the graph ends
  sim_nice: 0                     # niceness of the simulator (it stands in for the robot's own computer)
  sim_cpus: []                    # the CPUs the simulator may run on ([] = all; docs/launcher.md "Scheduling")
  viewer_nice: 0                  # niceness of the web viewer's process (it adds its own `nice` parameter, 10)
nodes:
  - name: sim
    package: anyteleop_sim_bridge
    executable: sim_bridge
    params_files: [config/nodes/sim_bridge.yaml]
    parameters: {scene: "${arg:scene}", seed: "${arg:seed}", robots: "${arg:robots}"}
    nice: "${arg:sim_nice}"
    cpus: "${arg:sim_cpus}"
  - name: web_viewer
    package: anyteleop_web
    executable: web_viewer
    nice: "${arg:viewer_nice}"
    params_files: [config/nodes/web_viewer.yaml]
    parameters: {scene_file: "config/scenes/${arg:scene}.yaml", operators: "${arg:operators}",
                 port: "${arg:port}", host: "${arg:viewer_host}", robots: "${arg:robots}",
                 operate_operator: "${arg:operate_operator}"}
  - name: recorder
    package: anyteleop_bringup
    executable: recorder
    parameters: {output: "${arg:bag}", topics: "${arg:record_topics}"}
    nice: 10                         # off the critical path: the detector and motion come first
  - name: monitor
    package: anyteleop_bringup
    executable: monitor
    nice: 10
    parameters: {summary_path: "${arg:summary}", status_period: 2.0, duration: "${arg:duration}",
                 banner: "web viewer: http://127.0.0.1:${arg:port}/"}
    shutdown_on_exit: true
