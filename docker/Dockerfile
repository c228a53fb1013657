# AnyTeleop on ROS 2 Jazzy: the workspace colcon-built on the official ROS image.
#   docker compose -f docker/compose.yaml up demo
FROM ros:jazzy

# config/ and robots/ are installed into /ws/install/anyteleop_core/share/anyteleop_core by colcon
# and found there through the ament index (no ANYTELEOP_ROOT needed)
ENV DEBIAN_FRONTEND=noninteractive \
    PYTHONUNBUFFERED=1
# cmake/g++ come with the image; Mesa EGL for the synthetic operator's renderer
RUN apt-get update && apt-get install -y --no-install-recommends \
        python3-pip python3-venv python3-colcon-common-extensions \
        libegl1 libegl-mesa0 libgl1-mesa-dri libgles2 \
        ros-jazzy-rosbag2-storage-mcap \
    && rm -rf /var/lib/apt/lists/*

# Python dependencies in a venv that also sees the apt-installed ROS Python
# packages (rclpy comes from /opt/ros/jazzy, not from the PyPI wheels).
RUN python3 -m venv --system-site-packages /opt/anyteleop-venv
ENV PATH=/opt/anyteleop-venv/bin:$PATH
WORKDIR /ws/src/anyteleop
COPY requirements.txt requirements-nodeps.txt ./
RUN grep -v -e '^ros-jazzy' -e '^catkin-pkg' -e '^colcon-common-extensions' requirements.txt > /tmp/requirements-docker.txt \
    && pip install --no-cache-dir -r /tmp/requirements-docker.txt \
    && pip install --no-cache-dir --no-deps -r requirements-nodeps.txt

COPY anyteleop_msgs ./anyteleop_msgs
COPY anyteleop_core ./anyteleop_core
COPY anyteleop_ros ./anyteleop_ros
COPY anyteleop_bringup ./anyteleop_bringup
COPY anyteleop_detection ./anyteleop_detection
COPY anyteleop_fusion ./anyteleop_fusion
COPY anyteleop_retargeting ./anyteleop_retargeting
COPY anyteleop_motion ./anyteleop_motion
COPY anyteleop_sim_bridge ./anyteleop_sim_bridge
COPY anyteleop_web ./anyteleop_web
COPY config ./config
COPY robots ./robots

WORKDIR /ws
RUN . /opt/ros/jazzy/setup.sh \
    && colcon build --base-paths src --cmake-args -DBUILD_TESTING=OFF \
        -DPython3_EXECUTABLE=/opt/anyteleop-venv/bin/python

COPY docker/entrypoint.sh /entrypoint.sh
WORKDIR /ws/src/anyteleop
ENTRYPOINT ["/entrypoint.sh"]
CMD ["ros2", "run", "anyteleop_bringup", "anyteleop", "launch", "demo"]
