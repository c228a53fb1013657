# AnyTeleop on ROS 2 Jazzy (rclpy from the PyPI wheels), installed by the project's own
# scripts/setup.sh on Debian 12, exactly as `make test` sets a machine up.
#   docker compose -f docker/compose.yaml up demo
#   docker build -f docker/Dockerfile --build-arg BASE=local/debian:bookworm .   # a local base image
# BASE must be Debian 12 (bookworm); scripts/docker_base.sh makes one where no registry is reachable.
ARG BASE=debian:bookworm
FROM ${BASE}

ENV DEBIAN_FRONTEND=noninteractive \
    PYTHONUNBUFFERED=1 \
    LANG=C.UTF-8
# what scripts/setup.sh itself needs; it installs the rest (cmake, g++, Mesa EGL, ...).
# ca-certificates first: its postinst adds any CA in /usr/local/share/ca-certificates of the base.
RUN apt-get update && apt-get install -y --no-install-recommends \
        ca-certificates python3 python3-venv python3-dev procps \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /opt/anyteleop
# Layer 1, the dependencies (rebuilt only when these inputs change): Debian packages, the
# venv with the pinned wheels (MediaPipe's hand models ship inside its wheel), anyteleop_msgs.
COPY requirements.txt requirements-nodeps.txt constraints.txt ./
COPY scripts/setup.sh scripts/fix_ros_wheel_cmake.py ./scripts/
COPY anyteleop_msgs ./anyteleop_msgs
RUN bash scripts/setup.sh && rm -rf /var/lib/apt/lists/* /root/.cache/pip

# Layer 2, the source: the ament_python packages installed editable; config/ and robots/
# are read from this tree (anyteleop_core/paths.py).
COPY anyteleop_core ./anyteleop_core
COPY anyteleop_ros ./anyteleop_ros
COPY anyteleop_detection ./anyteleop_detection
COPY anyteleop_fusion ./anyteleop_fusion
COPY anyteleop_retargeting ./anyteleop_retargeting
COPY anyteleop_motion ./anyteleop_motion
COPY anyteleop_sim_bridge ./anyteleop_sim_bridge
COPY anyteleop_web ./anyteleop_web
COPY anyteleop_bringup ./anyteleop_bringup
COPY config ./config
COPY robots ./robots
RUN bash scripts/setup.sh && rm -rf /root/.cache/pip
ENV PATH=/opt/anyteleop/.venv/bin:$PATH

# Layer 3, the synthetic operator's frames for every compose service, rendered by the
# synthetic_camera node itself (into /root/.cache/anyteleop): the containers start
# without rendering and without network access.
COPY docker/compose.yaml docker/prerender.py ./docker/
RUN python docker/prerender.py docker/compose.yaml
COPY docker/entrypoint.sh ./docker/

ENTRYPOINT ["/opt/anyteleop/docker/entrypoint.sh"]
CMD ["anyteleop", "launch", "config/graphs/demo.yaml"]
