# One operator unit of the collaborative setup, for an operator's own machine:
#   .venv/bin/anyteleop launch config/graphs/collaborative_operator.yaml operator:=/operator1
# The server runs collaborative_server.yaml. Both sides: the same ROS_DOMAIN_ID; where
# multicast does not cross the network, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and
# ROS_STATIC_PEERS=<the other host> (README "Several machines").
description: one operator unit (synthetic operator camera, detector, fusion)
args:
  operator: /operator0
  motion: teleop_demo
  background: plain
include:
  - file: config/graphs/parts/operator_synthetic.yaml
    args: {operator: "${arg:operator}", motion: "${arg:motion}", background: "${arg:background}"}
