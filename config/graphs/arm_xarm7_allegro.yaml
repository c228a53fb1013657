# The full graph (synthetic operator, 1 RGB-D camera, relocate scene) with the xarm7_allegro robot
# (config/robots/xarm7_allegro.yaml) in the scene slot robot0. Same as: demo.yaml robot:=xarm7_allegro
description: synthetic operator -> xarm7_allegro, relocate
args:
  duration: 0
include:
  - file: config/graphs/demo.yaml
    args: {robot: xarm7_allegro, duration: "${arg:duration}"}
