# Poses of named scene objects (published by the simulation bridge).
# header.frame_id is the world frame ("world"); names[i] goes with poses[i].
std_msgs/Header header
string[] names
geometry_msgs/Pose[] poses
