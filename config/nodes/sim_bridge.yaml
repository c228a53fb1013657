# Defaults of `anyteleop_sim_bridge sim_bridge` (standard ROS 2 params file; docs/sim.md).
# The scene (robots, namespaces, base poses, objects, task) is config/scenes/<scene>.yaml.
# Every value here is the node's declared default (its PARAMETERS table; test/test_parameters.py
# keeps them equal): a starting point to copy and change for a graph.
/**:
  ros__parameters:
    scene: relocate             # config/scenes/<name>.yaml or a path
    robots: [""]                # overrides "<robot name>:<robot config>" (e.g. robot0:xarm7_allegro); [""] = the scene's
    seed: 0                     # randomisation seed of the initial states
    real_time: true             # pace physics to the wall clock; false = as fast as possible
    joint_states_rate: 120.0    # Hz: joint states every round(physics_rate / this) steps (240/2)
    object_poses_rate: 60.0     # Hz (rounded to a divisor of the joint-state rate)
    task_state_rate: 10.0       # Hz, and on every change (latched topic)
    reset_randomize: true       # scene/reset draws a new random initial state (false: the first one again)
    success_hold_s: 0.5         # the success test must hold this long to end an episode as succeeded
    gui: false                  # pybullet GUI (needs a display)
    camera_enabled: false       # render scene/camera/color/image_raw (TINY renderer, CPU)
    camera_rate: 10.0
    camera_width: 320
    camera_height: 240
    camera_eye: [1.3, 0.0, 0.7]
    camera_target: [0.4, 0.0, 0.1]
    camera_fov_deg: 60.0
