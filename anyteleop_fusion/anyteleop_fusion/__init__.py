"""Multi-camera hand detection fusion with self-calibration (no extrinsics needed)."""
