# The real xArm6 + Allegro cell (config/graphs/real_xarm6_allegro.yaml): the
# table the robot base stands on, which motion keeps the arm and hand away
# from. Measure your own cell and edit the table (world = the robot base frame
# here: link_base at the origin, the table top at z = 0).
description: real xArm6 + Allegro on its table (no task objects)
table: {shape: box, size: [1.4, 1.6, 0.05], pose: {xyz: [0.35, 0.0, -0.025]}}
robots:
  - name: robot0
    robot: xarm6_allegro
    base: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
task:
  type: none
