"""Camera drivers, the synthetic operator and MediaPipe hand detection with wrist pose estimation."""
