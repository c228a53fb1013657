"""The constants of the anyteleop_msgs messages, for the modules that do not import the messages.

Logic modules import no ROS package, so the message constants they need are
defined here once, with their names as in the ``.msg`` files
(``test/test_message_constants.py`` checks every one against the built messages).
"""
from __future__ import annotations

# HandDetection.state and OperatorHand.state
STATE_LOST = 0
STATE_TRACKING = 1
STATE_REACQUIRED = 2                  # tracking resumed: consumers re-anchor (no jump)
STATE_NAMES = {STATE_LOST: 'lost', STATE_TRACKING: 'tracking', STATE_REACQUIRED: 'reacquired'}

# HandDetection.wrist_pose_source and OperatorHand.wrist_pose_source
POSE_SOURCE_NONE = 0
POSE_SOURCE_RGB = 1
POSE_SOURCE_RGBD = 2

# OperatorHand.calibration_state
CALIBRATION_NOT_NEEDED = 0
CALIBRATION_IN_PROGRESS = 1
CALIBRATION_DONE = 2
CALIBRATION_LOADED = 3
CALIBRATION_NAMES = {CALIBRATION_NOT_NEEDED: 'not_needed', CALIBRATION_IN_PROGRESS: 'in_progress',
                     CALIBRATION_DONE: 'done', CALIBRATION_LOADED: 'loaded'}

# TaskState.episode_state
EPISODE_IDLE = 0
EPISODE_RUNNING = 1
EPISODE_SUCCEEDED = 2
EPISODE_STOPPED = 3
EPISODE_NAMES = {EPISODE_IDLE: 'idle', EPISODE_RUNNING: 'running', EPISODE_SUCCEEDED: 'succeeded',
                 EPISODE_STOPPED: 'stopped'}

#: message type -> the names of its constants defined here
MESSAGE_CONSTANTS = {
    'HandDetection': ('STATE_LOST', 'STATE_TRACKING', 'STATE_REACQUIRED',
                      'POSE_SOURCE_NONE', 'POSE_SOURCE_RGB', 'POSE_SOURCE_RGBD'),
    'OperatorHand': ('STATE_LOST', 'STATE_TRACKING', 'STATE_REACQUIRED', 'CALIBRATION_NOT_NEEDED',
                     'CALIBRATION_IN_PROGRESS', 'CALIBRATION_DONE', 'CALIBRATION_LOADED'),
    'TaskState': ('EPISODE_IDLE', 'EPISODE_RUNNING', 'EPISODE_SUCCEEDED', 'EPISODE_STOPPED'),
}
