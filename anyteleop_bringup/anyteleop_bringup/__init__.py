"""Graph launcher, demo recorder, robot registry and the shared runtime helpers of the AnyTeleop graph."""
