#!/usr/bin/env bash
# Run the command in the AnyTeleop environment: the project venv first on PATH; with a ROS
# install in the image (docker/Dockerfile.ros) that install and its workspace sourced too.
set -e
# Each container is its own host: a machine id of its own. Fast DDS takes its host identity
# from /etc/machine-id; containers of one image would share the image's id, take each other for
# processes of one host and send their data through shared memory they do not share (their
# /dev/shm differs), so that nothing arrives across containers.
if [ -w /etc ]; then
  tr -d '-' < /proc/sys/kernel/random/uuid > /etc/machine-id
fi
if [ -f /opt/ros/jazzy/setup.bash ]; then
  . /opt/ros/jazzy/setup.bash
  [ -f /ws/install/setup.bash ] && . /ws/install/setup.bash
fi
exec "$@"
