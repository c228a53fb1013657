"""pybullet simulation bridge with manipulation tasks, and the real robot (ros2_control) bridge."""
