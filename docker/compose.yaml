# docker compose -f docker/compose.yaml up demo                          # Compose v2
# docker-compose -f docker/compose.yaml up demo                          # Debian's Compose 1.29
# docker compose -f docker/compose.yaml --profile collaborative up      # two operator units + server
#
# Environment (all optional):
#   BASE=local/debian:bookworm   the image's Debian 12 base (default the public debian:bookworm)
#   DURATION=30                  s of teleoperation once the pipeline is up, then the graph ends
#                                (default 0: until Ctrl-C / `docker compose down`)
#   ROS_DOMAIN_ID=7              isolates this graph from others on the network (default 0)
#   ANYTELEOP_BAGS=/abs/dir      where the bags go on the host (default ./bags beside this repository)
#   ANYTELEOP_VIEWER_PORT=7070   the viewer's port on the host's loopback
# The web viewer is published on the host's loopback only; inside a container it has to
# listen on 0.0.0.0 to be reachable through the port mapping at all, which is why the
# services set viewer_host:=0.0.0.0 and the mapping, not the viewer, keeps it local.
# To reach it from another machine use an SSH tunnel (docs/web.md "Remote access").
# Ctrl-C / `docker compose down` stops every node (SIGTERM through the container's init to the
# launcher) and the recorder finalises its bag before the grace period ends.
x-anyteleop: &anyteleop
  build:
    context: ..
    dockerfile: docker/Dockerfile
    args:
      BASE: ${BASE:-debian:bookworm}
  image: anyteleop:latest
  init: true
  shm_size: 512m                 # Fast DDS carries the images through shared memory
  cap_add: [SYS_NICE]            # the demo graph's nice -5 for the teleop path (docs/launcher.md Scheduling)
  stop_grace_period: 30s
  environment:
    ROS_DOMAIN_ID: ${ROS_DOMAIN_ID:-0}
  volumes:
    - ${ANYTELEOP_BAGS:-../bags}:/opt/anyteleop/bags

services:
  # the main job on its embedded default input (synthetic operator -> ... -> sim, viewer, recorder)
  demo:
    <<: *anyteleop
    command: ["anyteleop", "launch", "config/graphs/demo.yaml", "viewer_host:=0.0.0.0",
              "duration:=${DURATION:-0}"]
    ports:
      - "127.0.0.1:${ANYTELEOP_VIEWER_PORT:-7070}:7070"

  # collaborative mode: two operator units and the central server as separate containers on
  # the project's network (DDS discovery by multicast; each container is its own DDS host:
  # docker/entrypoint.sh). Not a Docker `internal` network: DDS discovery between the
  # containers fails on one.
  operator0:
    <<: *anyteleop
    profiles: [collaborative]
    command: ["anyteleop", "launch", "config/graphs/collaborative_operator.yaml",
              "operator:=/operator0", "motion:=teleop_demo"]
  operator1:
    <<: *anyteleop
    profiles: [collaborative]
    command: ["anyteleop", "launch", "config/graphs/collaborative_operator.yaml",
              "operator:=/operator1", "motion:=relocate", "background:=office"]
  server:
    <<: *anyteleop
    profiles: [collaborative]
    command: ["anyteleop", "launch", "config/graphs/collaborative_server.yaml", "viewer_host:=0.0.0.0",
              "duration:=${DURATION:-0}"]
    ports:
      - "127.0.0.1:${ANYTELEOP_VIEWER_PORT:-7070}:7070"
