"""AnyTeleop ground package: pure Python, imports no rclpy and no other AnyTeleop package."""
