"""Demonstrations for imitation learning: recorded through the teleoperation chain, trained, evaluated."""
