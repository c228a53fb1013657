# UR5 arm + Allegro right hand (the notes: the palm box extends 0.095 m behind
# palm_link, so the hand is mounted 0.095 m out along the flange z axis).
robot:
  arm: ur5
  hand: allegro_right
  mount: {xyz: [0.0, 0.0, 0.095], rpy: [0.0, 0.0, 0.0]}
