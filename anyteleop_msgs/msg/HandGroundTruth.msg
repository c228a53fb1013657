# Exact ground truth behind one synthetic camera frame (synthetic operator).
#
#   header.stamp     equals the stamp of the image it belongs to
#   header.frame_id  the camera optical frame
# Keypoints are 21 MediaPipe-order points, metres, row-major.

std_msgs/Header header
string camera_id
string handedness
float64[63] keypoints_camera    # in the camera optical frame
float64[63] keypoints_world     # in the world frame
float64[63] keypoints_wrist     # in the wrist frame (docs/interfaces.md)
geometry_msgs/Pose wrist_pose_camera
geometry_msgs/Pose wrist_pose_world
geometry_msgs/Pose camera_pose_world   # camera optical frame in the world frame
string motion_segment                  # name of the scripted motion segment
float64[] joint_angles                 # the hand model's joint angles, rad
