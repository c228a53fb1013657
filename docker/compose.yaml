# docker compose -f docker/compose.yaml up demo
# docker compose -f docker/compose.yaml --profile collaborative up
#
# ROS_DOMAIN_ID isolates this graph from others on the network (default 0).
# Bags go to ./bags beside this repository. The web viewer is published on the
# host's loopback only (127.0.0.1:7070); inside a container it has to listen on
# 0.0.0.0 to be reachable through the port mapping at all, which is why the
# services set host:=0.0.0.0 and the mapping, not the viewer, keeps it local.
# To reach it from another machine use an SSH tunnel (docs/web.md "Remote access").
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
  # the main job on its embedded default input (synthetic operator -> ... -> sim, viewer, recorder)
  demo:
    <<: *anyteleop
    command: ["ros2", "run", "anyteleop_bringup", "anyteleop", "launch", "config/graphs/demo.yaml",
              "viewer_host:=0.0.0.0"]
    ports:
      - "127.0.0.1:7070:7070"

  # collaborative mode: two operator units and the central server, as separate containers
  # on one bridge network (DDS discovery by multicast inside it)
  operator0:
    <<: *anyteleop
    profiles: [collaborative]
    command: ["ros2", "run", "anyteleop_bringup", "anyteleop", "launch", "config/graphs/collaborative_operator.yaml",
              "operator:=/operator0", "motion:=teleop_demo"]
  operator1:
    <<: *anyteleop
    profiles: [collaborative]
    command: ["ros2", "run", "anyteleop_bringup", "anyteleop", "launch", "config/graphs/collaborative_operator.yaml",
              "operator:=/operator1", "motion:=relocate", "background:=office"]
  server:
    <<: *anyteleop
    profiles: [collaborative]
    command: ["ros2", "run", "anyteleop_bringup", "anyteleop", "launch", "config/graphs/collaborative_server.yaml",
              "viewer_host:=0.0.0.0"]
    ports:
      - "127.0.0.1:7070:7070"
