# One camera's hand detection for one frame (published by anyteleop_detection).
#
# Frames and units (see docs/interfaces.md):
#   header.stamp     capture time of the image (copied from the image header)
#   header.frame_id  the camera's optical frame (x right, y down, z forward)
#   keypoints_wrist  21 MediaPipe-order keypoints in the WRIST frame, metres,
#                    row-major [x0, y0, z0, x1, ...]; wrist = origin,
#                    +z wrist -> middle MCP, +x palm normal (palm side),
#                    +y = z cross x (towards the thumb on a right hand,
#                    towards the little finger on a left hand).
#   keypoints_image  21 image keypoints, pixels, [u0, v0, u1, v1, ...]
#   keypoints_camera 21 keypoints in the camera optical frame, metres; valid
#                    only when has_keypoints_camera is true (needs depth).
#   wrist_pose       pose of the wrist frame in the camera optical frame.

uint8 STATE_LOST=0        # no hand in this frame (nothing else is valid)
uint8 STATE_TRACKING=1    # hand tracked continuously since the last frame
uint8 STATE_REACQUIRED=2  # hand found again after a loss or an implausible
                          # jump: downstream must re-anchor, not jump

uint8 POSE_SOURCE_NONE=0  # no wrist pose (wrist_pose is identity, ignore it)
uint8 POSE_SOURCE_RGB=1   # from RGB only (PnP against metric landmarks)
uint8 POSE_SOURCE_RGBD=2  # from depth (rigid fit to back-projected points)

std_msgs/Header header
string camera_id
string handedness              # "right" or "left": the operator's anatomical hand
float32 handedness_score       # 0..1
uint8 state
float64[63] keypoints_wrist
float32[42] keypoints_image
bool has_keypoints_camera
float64[63] keypoints_camera
geometry_msgs/Pose wrist_pose
uint8 wrist_pose_source
float64[] shape_descriptor     # normalised bone lengths (documented in docs/interfaces.md)
float32 detection_score        # the detector's own score, 0..1
float32 confidence             # 0..1, combined quality of this detection
