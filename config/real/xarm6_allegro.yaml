# xArm6 + Allegro (the paper's real-robot setup) on real hardware: xarm_ros2 (xarm_controller, ros2_control) for
# the arm and Wonik's allegro_hand_ros2 for the hand. docs/sim.md has the recipe.
description: xArm6 (xarm_ros2) + Allegro Hand V4 (allegro_hand_ros2)
robot: xarm6_allegro
joint_states_topics: [/joint_states]
command_timeout: 0.2
state_timeout: 0.5
max_deviation: 0.35
controllers:
  # xarm_ros2 (xarm_moveit_config / xarm_controller with ros2_control):
  # JointTrajectoryController "xarm6_traj_controller", joints joint1..joint6
  # (with a prefix the names change accordingly).
  - name: xarm6_traj_controller
    type: joint_trajectory
    time_from_start: 0.0
    joints:
      - {driver: joint1, project: joint1}
      - {driver: joint2, project: joint2}
      - {driver: joint3, project: joint3}
      - {driver: joint4, project: joint4}
      - {driver: joint5, project: joint5}
      - {driver: joint6, project: joint6}
  # Allegro Hand V4, Wonik's ROS 2 stack (allegro_hand_ros2, ros2_control): ForwardCommandController
  # "allegro_hand_position_controller", joints ah_joint<finger><k> with finger 0 = thumb, 1 = index,
  # 2 = middle, 3 = ring (the project's URDF numbers index 0-3, middle 4-7, ring 8-11, thumb 12-15).
  # Check the zero and the direction of each joint against the driver's URDF before the first run;
  # put any difference in scale (-1 flips a joint) and offset (rad).
  - name: allegro_hand_position_controller
    type: forward_position
    joints:
      - {driver: ah_joint00, project: joint_12.0}
      - {driver: ah_joint01, project: joint_13.0}
      - {driver: ah_joint02, project: joint_14.0}
      - {driver: ah_joint03, project: joint_15.0}
      - {driver: ah_joint10, project: joint_0.0}
      - {driver: ah_joint11, project: joint_1.0}
      - {driver: ah_joint12, project: joint_2.0}
      - {driver: ah_joint13, project: joint_3.0}
      - {driver: ah_joint20, project: joint_4.0}
      - {driver: ah_joint21, project: joint_5.0}
      - {driver: ah_joint22, project: joint_6.0}
      - {driver: ah_joint23, project: joint_7.0}
      - {driver: ah_joint30, project: joint_8.0}
      - {driver: ah_joint31, project: joint_9.0}
      - {driver: ah_joint32, project: joint_10.0}
      - {driver: ah_joint33, project: joint_11.0}
