# Defaults of `anyteleop_sim_bridge real_bridge` (standard ROS 2 params file; docs/sim.md).
# Joint maps, controllers, timeouts and limits are in config/real/<config>.yaml.
# Run it in the robot's namespace (/robot0): it subscribes joint_command and
# publishes joint_states and hold there.
# Every value here is the node's declared default (its PARAMETERS table; test/test_parameters.py
# keeps them equal): a starting point to copy and change for a graph.
/**:
  ros__parameters:
    config: ur5_allegro         # config/real/<name>.yaml or a path
    robot: ""                   # overrides the config's robot (config/robots/<name>.yaml)
    watchdog_rate: 120.0        # Hz of the stale-command / stale-state check and of the braking commands
    realtime_priority: 20       # SCHED_FIFO priority of the executor thread (0 = normal scheduling)
