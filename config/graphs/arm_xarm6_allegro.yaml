# The full graph (synthetic operator, 1 RGB-D camera, relocate scene) with the xarm6_allegro robot
# (config/robots/xarm6_allegro.yaml) in the scene slot robot0. Same as: demo.yaml robot:=xarm6_allegro
description: synthetic operator -> xarm6_allegro, relocate
args:
  duration: 0
include:
  - file: config/graphs/demo.yaml
    args: {robot: xarm6_allegro, duration: "${arg:duration}"}
