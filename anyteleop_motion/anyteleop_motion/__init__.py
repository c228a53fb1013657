"""Collision-aware 120 Hz arm and hand motion generation (QP IK + Ruckig)."""
