# UR5 + Allegro on real hardware: ur_robot_driver (ros2_control) for the arm and
# Wonik's allegro_hand_ros2 for the hand. docs/sim.md has the launch and remapping recipe.
description: UR5 (ur_robot_driver) + Allegro Hand V4 (allegro_hand_ros2)
robot: ur5_allegro
# ur_robot_driver's joint_state_broadcaster and the hand's both publish /joint_states
# when each runs its own controller manager in the root namespace; list both topics if
# you put them in namespaces (e.g. [/ur/joint_states, /allegro/joint_states]).
joint_states_topics: [/joint_states]
command_timeout: 0.2
state_timeout: 0.5
max_deviation: 0.35
controllers:
  # ur_robot_driver: scaled_joint_trajectory_controller (speed-scaled JointTrajectoryController).
  # With a tf_prefix (e.g. "ur_"), the driver's joint names carry it: edit the driver names.
  # For the lowest latency use forward_position_controller instead (type: forward_position).
  - name: scaled_joint_trajectory_controller
    type: joint_trajectory
    time_from_start: 0.0          # keep the motion node's one-cycle horizon
    joints:
      - {driver: shoulder_pan_joint, project: shoulder_pan_joint}
      - {driver: shoulder_lift_joint, project: shoulder_lift_joint}
      - {driver: elbow_joint, project: elbow_joint}
      - {driver: wrist_1_joint, project: wrist_1_joint}
      - {driver: wrist_2_joint, project: wrist_2_joint}
      - {driver: wrist_3_joint, project: wrist_3_joint}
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
limits:
  # keep the elbow away from its self-collision range on the real arm
  elbow_joint: {lower: -3.0, upper: 3.0}
