# Scripted operator motions (anyteleop_detection.synthetic.motion), written for a RIGHT hand;
# a left hand performs the mirror image (plane x = 0).
# World frame: z up, metres; the front camera cam0 of every rig looks at the workspace
# centre (0, 0, 0.30) from -y; the wrist at (0, 0, 0.21) puts the palm centre there.
# orientation: degrees relative to "palm facing cam0, fingers up" (see motion.py);
# durations in seconds; min-jerk moves; stress: true marks segments meant to defeat a
# single camera (fast sweep -> tracking loss, edge-on -> multi-camera fusion).
motions:
  teleop_demo:      # ~27 s: every teleoperation gesture once, ends where it started
    start: {shape: spread, position: [0.0, 0.0, 0.21], orientation: {flexion: -8}}
    segments:
      - {name: calibration_spread, duration: 0.6, hold: 2.4, shape: spread, offset: [0.0, 0.0, 0.006]}
      - {name: reach, duration: 1.0, shape: open, orientation: {pronation: 10, flexion: 5}}
      - {name: reach, duration: 1.5, shape: pregrasp, position: [0.06, -0.10, 0.19],
         orientation: {pronation: 35, flexion: 25}}
      - {name: power_grasp, duration: 0.9, hold: 0.5, shape: power_grasp}
      - {name: lift, duration: 1.4, hold: 0.3, offset: [0.0, 0.02, 0.09]}
      - {name: wrist_rotation, duration: 1.5, orientation: {pronation: 125, flexion: 15}}
      - {name: wrist_rotation, duration: 1.5, orientation: {pronation: 15, flexion: 15}}
      - {name: place, duration: 1.3, offset: [-0.10, 0.06, -0.09]}
      - {name: release, duration: 0.9, hold: 0.4, shape: open, orientation: {pronation: 10, flexion: 5}}
      - {name: precision_pinch, duration: 1.2, shape: pregrasp, position: [-0.02, -0.05, 0.20],
         orientation: {pronation: 30, flexion: -5}}
      - {name: precision_pinch, duration: 0.8, hold: 0.8, shape: pinch}
      - {name: release, duration: 0.7, hold: 0.3, shape: open}
      - {name: pointing, duration: 1.0, shape: point, orientation: {pronation: 15, flexion: -15}}
      - {name: pointing, duration: 1.4, offset: [0.10, 0.0, 0.05], orientation: {pronation: 25, flexion: -5, deviation: -15}}
      - {name: pointing, duration: 1.2, offset: [-0.14, 0.03, -0.04], orientation: {pronation: 5, flexion: -20, deviation: 10}}
      - {name: edge_on, stress: true, duration: 1.2, hold: 1.0, shape: open, position: [0.0, 0.0, 0.21],
         orientation: {pronation: 90, flexion: 0}}
      - {name: rest, duration: 1.0, orientation: {pronation: 0, flexion: -5}}
      - {name: fast, stress: true, duration: 0.35, offset: [0.30, 0.0, 0.06]}
      - {name: fast, stress: true, duration: 0.35, offset: [-0.30, 0.0, -0.06]}
      - {name: rest, duration: 0.6, hold: 1.4, shape: open, position: [0.0, 0.0, 0.21]}

  calibration:      # 3 s spread fingers, then relax: what the fusion module expects first
    start: {shape: spread, position: [0.0, 0.0, 0.21], orientation: {flexion: -8}}
    segments:
      - {name: calibration_spread, duration: 0.6, hold: 2.4, shape: spread, offset: [0.0, 0.0, 0.006]}
      - {name: rest, duration: 1.0, hold: 1.0, shape: relaxed}

  relocate:         # ~16 s pick-and-place: reach down, power grasp, lift, carry 0.2 m to +x, lower, release
    start: {shape: spread, position: [-0.08, 0.0, 0.22], orientation: {flexion: -8}}
    segments:
      - {name: calibration_spread, duration: 0.6, hold: 2.4, shape: spread, offset: [0.0, 0.0, 0.006]}
      - {name: reach, duration: 1.8, shape: pregrasp, position: [-0.10, -0.06, 0.18],
         orientation: {pronation: 20, flexion: 45}}
      - {name: power_grasp, duration: 0.9, hold: 0.6, shape: power_grasp}
      - {name: lift, duration: 1.2, offset: [0.0, 0.0, 0.08]}
      - {name: transport, duration: 2.2, offset: [0.20, 0.0, 0.0], orientation: {pronation: 25, flexion: 40}}
      - {name: place, duration: 1.2, hold: 0.3, offset: [0.0, 0.0, -0.08]}
      - {name: release, duration: 0.9, hold: 0.5, shape: open}
      - {name: retreat, duration: 1.5, hold: 1.0, shape: relaxed, offset: [0.0, 0.06, 0.10],
         orientation: {pronation: 10, flexion: 0}}

  # bimanual (synthetic_camera handedness: both): the right hand's and the left hand's motions, 12 s each,
  # closing at different times (right 3-5.5 s, left 6.5-9 s) so that each robot hand's trajectory is its own
  bimanual_right:
    start: {shape: spread, position: [0.0, 0.0, 0.21], orientation: {flexion: -8}}
    segments:
      - {name: calibration_spread, duration: 0.6, hold: 2.4, shape: spread, offset: [0.0, 0.0, 0.006]}
      - {name: power_grasp, duration: 0.8, hold: 1.7, shape: power_grasp, offset: [0.0, 0.0, 0.03]}
      - {name: release, duration: 0.8, hold: 2.2, shape: open, offset: [0.0, 0.0, -0.03]}
      - {name: rest, duration: 1.0, hold: 2.5, shape: relaxed, orientation: {pronation: 10, flexion: 0}}
  bimanual_left:
    start: {shape: spread, position: [0.0, 0.0, 0.21], orientation: {flexion: -8}}
    segments:
      - {name: calibration_spread, duration: 0.6, hold: 2.4, shape: spread, offset: [0.0, 0.0, 0.006]}
      - {name: rest, duration: 0.8, hold: 2.7, shape: open, offset: [0.02, 0.0, 0.0]}
      - {name: power_grasp, duration: 0.8, hold: 1.7, shape: power_grasp, offset: [0.0, 0.0, 0.03]}
      - {name: release, duration: 0.8, hold: 2.2, shape: open, offset: [-0.02, 0.0, -0.03]}

  static_open:      # a still open hand (tests, demos)
    start: {shape: open, position: [0.0, 0.0, 0.21]}
    segments:
      - {name: rest, duration: 0.0, hold: 10.0}
