# The full graph (synthetic operator, 1 RGB-D camera, relocate scene) with the iiwa_inspire robot
# (config/robots/iiwa_inspire.yaml) in the scene slot robot0. Same as: demo.yaml robot:=iiwa_inspire
description: synthetic operator -> iiwa_inspire, relocate
args:
  duration: 0
include:
  - file: config/graphs/demo.yaml
    args: {robot: iiwa_inspire, duration: "${arg:duration}"}
