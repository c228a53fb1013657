# Defaults of `anyteleop_sim_bridge fake_ros2_control` (a stand-in driver for tests and demos).
# Every value here is the node's declared default (its PARAMETERS table; test/test_parameters.py
# keeps them equal): a starting point to copy and change for a graph.
/**:
  ros__parameters:
    config: ur5_allegro         # config/real/<name>.yaml: the controllers and driver joint names it serves
    rate: 100.0                 # Hz of its joint states
    joint_order: [""]           # [""] = alphabetical (like ur_robot_driver: the bridge must reorder)
    initial_positions: [0.0]    # one per joint_order entry, or [0.0] for zeros
    start_delay_s: 0.0          # publish joint states only after this long
    joint_states_topic: /joint_states
    realtime_priority: 0        # > 0: SCHED_FIFO priority (a real driver runs real-time)
