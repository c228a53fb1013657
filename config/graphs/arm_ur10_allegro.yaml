# The full graph (synthetic operator, 1 RGB-D camera, relocate scene) with the ur10_allegro robot
# (config/robots/ur10_allegro.yaml) in the scene slot robot0. Same as: demo.yaml robot:=ur10_allegro
description: synthetic operator -> ur10_allegro, relocate
args:
  duration: 0
include:
  - file: config/graphs/demo.yaml
    args: {robot: ur10_allegro, duration: "${arg:duration}"}
