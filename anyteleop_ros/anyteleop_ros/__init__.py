"""ROS-side helpers every AnyTeleop node shares (node main, QoS, diagnostics, parameters, graph tests)."""
