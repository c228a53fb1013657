# docker compose -f docker/compose.yaml up demo
# docker compose -f docker/compose.yaml --profile collaborative up
#
# ROS_DOMAIN_ID isolates this graph from others on the network (default 0).
# Bags go to ./bags beside this repository. The web viewer is published on
# the host's loopback only (127.0.0.1); inside the container it must listen on
# 0.0.0.0 to be reachable through the port mapping at all.
x-anyteleop: &anyteleop
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: anyteleop:jazzy
  environment:
    ROS_DOMAIN_ID: ${ROS_DOMAIN_ID:-0}
  volumes:
    - ../bags:/ws/src/anyteleop/bags
    - ../config:/ws/src/anyteleop/config:ro

services:
  demo:
    <<: *anyteleop
    command: ["ros2", "run", "anyteleop_bringup", "anyteleop", "launch", "config/graphs/demo.yaml"]
    ports:
      - "127.0.0.1:8080:8080"
