"""meshcat web viewer and status page for remote and collaborative teleoperation."""
