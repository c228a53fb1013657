# The paper's real-robot setup: a webcam operator -> xArm6 + Allegro through
# ros2_control (xarm_ros2 JointTrajectoryController + allegro_hand_ros2 forward
# position controller). Start the drivers first (docs/sim.md "Remapping recipes"),
# then:   .venv/bin/anyteleop launch config/graphs/real_xarm6_allegro.yaml device:=0
# Without hardware, fake_driver:=true starts fake_ros2_control in their place.
description: webcam -> detection -> fusion -> retargeting -> motion -> real xArm6 + Allegro (ros2_control)
args:
  device: "0"
  camera_info: ""
  fake_driver: false              # true: fake_ros2_control stands in for the drivers (no hardware)
  scene: real_xarm6               # the cell (config/scenes/<scene>.yaml): the table motion avoids, drawn by the viewer
  bag: "bags/real_{stamp}"
  duration: 0                     # s once the pipeline is up (0 = until Ctrl-C)
  port: 7070
include:
  - file: config/graphs/parts/operator_camera.yaml
    args: {operator: /operator0, source: webcam, device: "${arg:device}", camera_info_file: "${arg:camera_info}"}
  - file: config/graphs/parts/robot.yaml
    args: {robot_ns: /robot0, robot: xarm6_allegro, operator: /operator0, scene: "${arg:scene}"}
nodes:
  - name: real_bridge
    package: anyteleop_sim_bridge
    executable: real_bridge
    namespace: /robot0
    params_files: [config/nodes/real_bridge.yaml]
    parameters: {config: xarm6_allegro}
  - name: fake_ros2_control
    package: anyteleop_sim_bridge
    executable: fake_ros2_control
    params_files: [config/nodes/fake_ros2_control.yaml]
    parameters: {config: xarm6_allegro}
    enabled: "${arg:fake_driver}"
  - name: web_viewer
    package: anyteleop_web
    executable: web_viewer
    params_files: [config/nodes/web_viewer.yaml]
    parameters: {scene_file: "config/scenes/${arg:scene}.yaml", robots: ["robot0:xarm6_allegro"], operators: [operator0],
                 port: "${arg:port}"}
  - name: recorder
    package: anyteleop_bringup
    executable: recorder
    parameters: {output: "${arg:bag}", topics: [/operator0/operator_hand, /robot0/hand_target, /robot0/wrist_target,
                                                /robot0/joint_command, /robot0/joint_states, /robot0/hold,
                                                /diagnostics]}
  - name: monitor
    package: anyteleop_bringup
    executable: monitor
    parameters: {banner: "web viewer: http://127.0.0.1:${arg:port}/", duration: "${arg:duration}"}
    shutdown_on_exit: true
