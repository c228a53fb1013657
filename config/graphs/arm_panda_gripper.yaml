# The full graph (synthetic operator, 1 RGB-D camera, relocate scene) with the panda_gripper robot
# (config/robots/panda_gripper.yaml) in the scene slot robot0. Same as: demo.yaml robot:=panda_gripper
description: synthetic operator -> panda_gripper, relocate
args:
  duration: 0
include:
  - file: config/graphs/demo.yaml
    args: {robot: panda_gripper, duration: "${arg:duration}"}
