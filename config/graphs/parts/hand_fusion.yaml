# One hand's fusion of a bimanual operator: fusion_node with `handedness: <hand>` in the
# operator namespace (it reads the operator's <camera>/hand_detection, where a detector with
# hands: both publishes one detection per hand per frame, and ignores the other hand's), its
# output remapped to <operator>/<hand>/operator_hand, so a robot part takes operator:=<operator>/<hand>.
args:
  operator: /operator0
  hand: right                    # right | left
  cameras: [cam0]                # the operator's cameras, reference first
nodes:
  - name: "fusion_${arg:hand}"
    package: anyteleop_fusion
    executable: fusion_node
    namespace: "${arg:operator}"
    params_files: [config/nodes/fusion_node.yaml]
    parameters: {cameras: "${arg:cameras}", handedness: "${arg:hand}"}
    remappings: {operator_hand: "${arg:hand}/operator_hand", fusion/recalibrate: "${arg:hand}/fusion/recalibrate"}
