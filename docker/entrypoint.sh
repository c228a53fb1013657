#!/usr/bin/env bash
# Source ROS and the workspace, then run the command (default: the demo graph).
set -e
. /opt/ros/jazzy/setup.bash
. /ws/install/setup.bash
exec "$@"
