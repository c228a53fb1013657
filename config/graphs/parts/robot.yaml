# One robot's teleoperation server part: retargeting + motion in the robot's
# namespace, fed by one operator's fused hand. Included by the graph files.
args:
  robot_ns: /robot0              # the robot's namespace (its joint_states / joint_command live there)
  robot: ur5_allegro             # config/robots/<name>.yaml
  operator: /operator0           # whose operator_hand drives this robot
  workspace_scale: 1.0
  scene: ""                      # the scene the robot stands in (config/scenes/<name>.yaml, the sim's scene):
                                 #   its static geometry is motion's collision world; "" = self-collision only
  container: ""                  # "" = retargeting and motion each in its own process; a name = both in one
  cpus: []                       # the CPUs retargeting and motion may run on ([] = all; docs/launcher.md)
  nice: 0                        # their niceness
nodes:
  - name: retargeting
    package: anyteleop_retargeting
    executable: retargeting_node
    namespace: "${arg:robot_ns}"
    container: "${arg:container}"
    cpus: "${arg:cpus}"
    nice: "${arg:nice}"
    params_files: [config/nodes/retargeting_node.yaml]
    parameters: {robot: "${arg:robot}", workspace_scale: "${arg:workspace_scale}"}
    remappings: {operator_hand: "${arg:operator}/operator_hand"}
  - name: motion
    package: anyteleop_motion
    executable: motion_node
    namespace: "${arg:robot_ns}"
    container: "${arg:container}"
    cpus: "${arg:cpus}"
    nice: "${arg:nice}"
    params_files: [config/nodes/motion_node.yaml]
    parameters: {robot: "${arg:robot}", scene: "${arg:scene}"}
