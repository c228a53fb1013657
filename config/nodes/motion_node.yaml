# Defaults of `anyteleop_motion motion_node` (standard ROS 2 params file).
# Kinematic limits, collision settings, workspace and safety timeouts are in the
# robot config (config/robots/<robot>.yaml, section motion:), not here.
# Every value here is the node's declared default (its PARAMETERS table; test/test_parameters.py
# keeps them equal): a starting point to copy and change for a graph.
/**:
  ros__parameters:
    robot: ur5_allegro            # a name from config/robots/ or a path to a robot config YAML
    scene: ""                     # the scene the robot stands in (config/scenes/<name>.yaml or a path): its static
                                  #   geometry (table, fixed objects) is the collision world; "" = self-collision only
    scene_robot: ""               # the robot's slot in the scene; "" = this node's namespace (robot0, ...)
    output_format: trajectory     # trajectory (joint_command) | forward_position (forward_position_controller/commands)
    rate_hz: 0.0                  # command rate; 0 = motion.rate_hz of the robot config (120)
    joint_names: [""]             # forward_position order; [""] = all joints in the model order
    diagnostics_period_s: 1.0
    realtime_priority: 20         # > 0: SCHED_FIFO priority of the control loop (executor: one lower); needs CAP_SYS_NICE, else a warning
    max_catchup_s: 0.1            # a loop later than this drops cycles instead of catching up
