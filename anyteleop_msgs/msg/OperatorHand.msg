# The fused hand of one operator (published by anyteleop_fusion), what
# retargeting consumes.
#
#   header.stamp     capture time of the selected camera's frame
#   header.frame_id  the operator frame "<operator>/operator": the reference
#                    camera's optical frame (all cameras rotated into it by
#                    the self-calibration)
#   keypoints_wrist  21 keypoints in the wrist frame, metres (same convention
#                    as HandDetection.keypoints_wrist)
#   wrist_pose       the fused wrist pose in the operator frame

uint8 STATE_LOST=0
uint8 STATE_TRACKING=1
uint8 STATE_REACQUIRED=2   # tracking resumed: consumers re-anchor (no jump)

uint8 CALIBRATION_NOT_NEEDED=0   # single camera: pass-through
uint8 CALIBRATION_IN_PROGRESS=1
uint8 CALIBRATION_DONE=2
uint8 CALIBRATION_LOADED=3       # extrinsics loaded from a saved file

std_msgs/Header header
string operator_id
string handedness
uint8 state
float64[63] keypoints_wrist
geometry_msgs/Pose wrist_pose
uint8 wrist_pose_source          # HandDetection.POSE_SOURCE_* of the selected camera
string camera_id                 # the camera selected for this frame
float32 confidence
uint8 calibration_state
float32 calibration_progress     # 0..1
float32 calibration_residual_deg # spread of the per-frame rotation estimates
