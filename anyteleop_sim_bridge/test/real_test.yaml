# A real-bridge config for the graph test: the UR5 + Allegro project robot on a
# made-up driver whose joint names carry a prefix, whose arm controller lists the
# joints in reverse order and whose hand needs a sign flip and an offset.
robot: ur5_allegro
joint_states_topics: [/joint_states]
command_timeout: 0.3
state_timeout: 0.5
max_deviation: 0.5
controllers:
  - name: arm_controller
    type: joint_trajectory
    joints:
      - {driver: ur_wrist_3_joint, project: wrist_3_joint}
      - {driver: ur_wrist_2_joint, project: wrist_2_joint}
      - {driver: ur_wrist_1_joint, project: wrist_1_joint}
      - {driver: ur_elbow_joint, project: elbow_joint}
      - {driver: ur_shoulder_lift_joint, project: shoulder_lift_joint}
      - {driver: ur_shoulder_pan_joint, project: shoulder_pan_joint}
  - name: hand_controller
    type: forward_position
    joints:
      - {driver: h00, project: joint_0.0, scale: -1.0}
      - {driver: h01, project: joint_1.0, offset: 0.1}
      - {driver: h02, project: joint_2.0}
      - {driver: h03, project: joint_3.0}
      - {driver: h04, project: joint_4.0}
      - {driver: h05, project: joint_5.0}
      - {driver: h06, project: joint_6.0}
      - {driver: h07, project: joint_7.0}
      - {driver: h08, project: joint_8.0}
      - {driver: h09, project: joint_9.0}
      - {driver: h10, project: joint_10.0}
      - {driver: h11, project: joint_11.0}
      - {driver: h12, project: joint_12.0}
      - {driver: h13, project: joint_13.0}
      - {driver: h14, project: joint_14.0}
      - {driver: h15, project: joint_15.0}
limits:
  elbow_joint: {lower: -1.0, upper: 1.0}
