# The graph `make demo` runs. (Foundation stage: a DDS check publisher and the
# recorder; the detection, retargeting, motion, simulation and viewer nodes
# replace it as they land.)
description: AnyTeleop demo graph
args:
  bag: "bags/demo_{stamp}"
nodes:
  - name: sequence_publisher
    package: anyteleop_bringup
    executable: sequence_publisher
    parameters: {joint_states_count: 3000, detections_count: 900, wait_for_subscribers: 1}
    shutdown_on_exit: true
  - name: recorder
    package: anyteleop_bringup
    executable: recorder
    parameters: {output: "${arg:bag}", topics: [/joint_states, /cam0/hand_detection]}
