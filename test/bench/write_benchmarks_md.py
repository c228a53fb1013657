"""docs/benchmarks.md: one table of measured numbers, generated from the benchmarks' JSON files in docs/benchmarks/.

    .venv/bin/python test/bench/write_benchmarks_md.py measure bench_sim.py --quick   # run a benchmark, keep its JSON
    .venv/bin/python test/bench/write_benchmarks_md.py write                         # regenerate docs/benchmarks.md
    .venv/bin/python test/bench/write_benchmarks_md.py check                         # exit 1 if the doc differs

``measure`` runs ``test/bench/<script> <args> --json docs/benchmarks/<script stem>.json`` and adds to the JSON a
``recorded`` object: the command, the date, the duration, the machine, and the 1-minute load average sampled
every second during the run (start, min, max, end), so every row of the table states the load it was measured at.
Each row of the table names the JSON file and the key its value came from; ``test/test_benchmarks_doc.py`` checks
that the committed document equals what this script writes from the committed JSON files.
"""
from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import shlex
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
BENCH_DIR = REPO / 'test' / 'bench'
JSON_DIR = REPO / 'docs' / 'benchmarks'
DOC = REPO / 'docs' / 'benchmarks.md'


@dataclass(frozen=True)
class Row:
    """One measured figure: ``keys`` are '/'-separated paths into the JSON file, formatted together by ``fmt``;
    ``targets`` (one per key, or None) are (operator, threshold) pairs the value is judged against."""
    what: str
    file: str
    keys: tuple[str, ...]
    fmt: str
    targets: tuple[tuple[str, float] | None, ...] = ()


def _ms(path: str) -> tuple[str, str]:
    return f'{path}/median', f'{path}/p99'


ROWS: tuple[Row, ...] = (
    Row('detection: raw MediaPipe per frame, 640x480, full / lite model (median)', 'bench_detection.json',
        ('raw_mediapipe_ms/640x480_full/median', 'raw_mediapipe_ms/640x480_lite/median'), '{:.1f} / {:.1f} ms'),
    Row('detection: `HandDetector` overhead over raw MediaPipe, 640x480, full / lite (median)',
        'bench_detection.json',
        ('detector_overhead_ms/640x480_full/median', 'detector_overhead_ms/640x480_lite/median'),
        '{:.2f} / {:.2f} ms', (('<=', 2.0), ('<=', 2.0))),
    Row('detection: image hop between processes, the nodes\' default (SHM profile, reliable, events executor), '
        'median / p99', 'bench_detection.json', _ms('image_hop_variants/shm_profile_reliable_events/image_hop_ms'),
        '{:.2f} / {:.1f} ms', (('<=', 3.0), None)),
    Row('detection: frames lost in that hop (of 150)', 'bench_detection.json',
        ('image_hop_variants/shm_profile_reliable_events/frames_lost',), '{}', (('==', 0),)),
    Row('detection: image hop with Fast DDS defaults, reliable / best effort (median)', 'bench_detection.json',
        ('image_hop_variants/fastdds_default_reliable_single/image_hop_ms/median',
         'image_hop_variants/fastdds_default_best_effort_single/image_hop_ms/median'), '{:.2f} / {:.2f} ms'),
    Row('detection: frames lost with Fast DDS defaults, best effort (of 150)', 'bench_detection.json',
        ('image_hop_variants/fastdds_default_best_effort_single/frames_lost',), '{}'),
    Row('detection: in-process capture (`capture: true`), capture to detection (median)', 'bench_detection.json',
        ('image_hop_ms_capture/median',), '{:.2f} ms', (('<=', 3.0),)),
    Row('detection: two 30 Hz cameras at once, driver + detector processes, full / lite (slower camera)',
        'bench_detection.json', ('fps_two_cameras/full_processes/min_fps', 'fps_two_cameras/lite_processes/min_fps'),
        '{:.1f} / {:.1f} Hz', (('>=', 29.7), ('>=', 29.7))),
    Row('detection: two 30 Hz cameras at once, in-process capture, full / lite (slower camera)',
        'bench_detection.json', ('fps_two_cameras/full_capture/min_fps', 'fps_two_cameras/lite_capture/min_fps'),
        '{:.1f} / {:.1f} Hz', (('>=', 29.7), ('>=', 29.7))),
    Row('synthetic operator: frames with the hand detected, core segments, 0.3-0.8 m, both hands, two backgrounds',
        'bench_synthetic.json', ('detection_rate',), '{:.1%}', (('>=', 0.95),)),
    Row('synthetic operator: image keypoint error through the detector (median / p90)', 'bench_synthetic.json',
        ('keypoint_2d_px/median', 'keypoint_2d_px/p90'), '{:.1f} / {:.1f} px'),
    Row('synthetic operator: detector wrist position error, RGB-D / RGB only (median)', 'bench_synthetic.json',
        ('wrist_position_mm/rgbd/median', 'wrist_position_mm/rgb/median'), '{:.1f} / {:.1f} mm'),
    Row('synthetic operator: render + read-back of one 640x480 frame, 1 camera / 3-camera rig (median)',
        'bench_synthetic.json', ('render_ms/median', 'render_ms_3_cameras/median'), '{:.1f} / {:.1f} ms'),
    Row('hand pose: RGB-D wrist position, operator calibrated, held-out / tuned renders (median)',
        'bench_hand_pose.json',
        ('held_out/wrist_position_mm/rgbd/all/median', 'tuned/wrist_position_mm/rgbd/all/median'),
        '{:.1f} / {:.1f} mm', (('<=', 10.0), None)),
    Row('hand pose: RGB-D wrist rotation, palm fit, held-out / tuned renders (median)', 'bench_hand_pose.json',
        ('held_out/wrist_rotation_deg/rgbd/all/median', 'tuned/wrist_rotation_deg/rgbd/all/median'),
        '{:.1f} / {:.1f} deg', (('<=', 8.0), None)),
    Row('hand pose: RGB only, operator hand calibrated, held-out wrist position at 0.3 / 0.45 / 0.6 / 0.8 m '
        '(median)', 'bench_hand_pose.json', tuple(f'held_out/wrist_position_mm/rgb_calibrated/{d}/median'
                                                  for d in ('0.3', '0.45', '0.6', '0.8')),
        '{:.0f} / {:.0f} / {:.0f} / {:.0f} mm', (('<=', 25.0),) * 4),
    Row('hand pose: RGB only, operator hand calibrated, held-out wrist rotation (median)', 'bench_hand_pose.json',
        ('held_out/wrist_rotation_deg/rgb_calibrated/all/median',), '{:.1f} deg'),
    Row('hand pose: RGB-D jitter at rest, filtered, held-out (median frame-to-frame)', 'bench_hand_pose.json',
        ('held_out/jitter_mm', 'held_out/jitter_deg'), '{:.2f} mm / {:.2f} deg', (('<=', 1.0), ('<=', 0.5))),
    Row('hand pose: lag added by the filter in motion, held-out / tuned', 'bench_hand_pose.json',
        ('held_out/lag_frames', 'tuned/lag_frames'), '{:.2f} / {:.2f} frames', (('<=', 1.0), ('<=', 1.0))),
    Row('hand pose: re-acquisitions of one camera\'s detector, continuous 30 fps runs, held-out / tuned',
        'bench_hand_pose.json', ('held_out/detector_reacquisitions_per_min', 'tuned/detector_reacquisitions_per_min'),
        '{:.1f} / {:.1f} per min', (('<=', 2.0), ('<=', 2.0))),
    *(Row(f'hand pose: fused minus best single camera, wrist position, {mode}, 2 / 3 cameras, {s.replace("_", "-")} '
          'rig (median)', 'bench_hand_pose.json',
          tuple(f'{s}/multi_camera/fused_vs_best_single_mm/{mode}/{n}_cameras' for n in (2, 3)),
          '{:+.1f} / {:+.1f} mm', (('<=', 0.0), ('<=', 0.0)))
      for s in ('held_out', 'tuned') for mode in ('rgbd', 'rgb')),
    *(Row(f'hand pose: self-calibration rotation error, {mode}, 2 / 3 cameras, held-out / tuned rig (worst camera)',
          'bench_hand_pose.json', tuple(f'{s}/multi_camera/calibration_error_deg/{mode}/{n}_cameras'
                                        for s in ('held_out', 'tuned') for n in (2, 3)),
          '{:.1f} / {:.1f} deg; {:.1f} / {:.1f} deg', (('<', 3.0),) * 4) for mode in ('rgb', 'rgbd')),
    Row('hand pose: re-acquisitions of the fused output, 3 cameras, RGB-D / RGB, held-out / tuned rig',
        'bench_hand_pose.json', tuple(f'{s}/multi_camera/reacquisitions_per_min/{mode}/3_cameras'
                                      for s in ('held_out', 'tuned') for mode in ('rgbd', 'rgb')),
        '{:.1f} / {:.1f}; {:.1f} / {:.1f} per min', (('<=', 2.0),) * 4),
    Row('retargeting: Allegro right, vector, solve per frame (median / p99)', 'bench_retargeting.json',
        _ms('vector/ours/time_ms'), '{:.2f} / {:.2f} ms', (('<=', 1.0), ('<=', 3.0))),
    Row('retargeting: Allegro right, vector, thread CPU time per frame (median / p99)', 'bench_retargeting.json',
        _ms('vector/ours/cpu_time_ms'), '{:.2f} / {:.2f} ms'),
    Row('retargeting: Allegro right, vector, fast gesture sequence, 3 mm noise, thread CPU per frame, held-out / tuned '
        '(median)', 'bench_retargeting.json', ('sequences/gestures_held_out/ours/cpu_time_ms/median',
                                               'sequences/gestures_tuned/ours/cpu_time_ms/median'),
        '{:.2f} / {:.2f} ms', (('<=', 1.0), ('<=', 1.0))),
    Row('retargeting: same, recorded keypoints in shuffled chunks, 3 mm noise (held-out), thread CPU (median / p99)',
        'bench_retargeting.json', _ms('sequences/recorded_jumps_held_out/ours/cpu_time_ms'), '{:.2f} / {:.2f} ms',
        (('<=', 1.0), None)),
    Row('retargeting: fast gesture sequence, CPU speed-up over dex-retargeting (same run), held-out / tuned',
        'bench_retargeting.json', ('sequences/gestures_held_out/cpu_speedup_median',
                                   'sequences/gestures_tuned/cpu_speedup_median'), '{:.1f}x / {:.1f}x'),
    Row('retargeting: fast gesture sequence, frames with objective <= the peer\'s + 1e-6, held-out / tuned',
        'bench_retargeting.json', ('sequences/gestures_held_out/frames_ours_converged_as_well_pct',
                                   'sequences/gestures_tuned/frames_ours_converged_as_well_pct'),
        '{:.1f} / {:.1f} %', (('>=', 95.0), ('>=', 95.0))),
    Row('retargeting: same, each frame solved from the peer\'s previous solution, held-out / tuned',
        'bench_retargeting.json', ('sequences/gestures_held_out/same_start/ours_lower_objective_pct',
                                   'sequences/gestures_tuned/same_start/ours_lower_objective_pct'),
        '{:.1f} / {:.1f} %'),
    Row('retargeting: same, the peer solving each frame from our previous solution, held-out / tuned',
        'bench_retargeting.json', ('sequences/gestures_held_out/peer_from_ours/ours_converged_as_well_pct',
                                   'sequences/gestures_tuned/peer_from_ours/ours_converged_as_well_pct'),
        '{:.1f} / {:.1f} %'),
    Row('retargeting: fast gesture sequence, distance from the own problem\'s optimum, ours / peer (p99 objective '
        'gap, held-out)', 'bench_retargeting.json', ('sequences/gestures_held_out/ours/optimality_gap/p99',
                                                     'sequences/gestures_held_out/peer/optimality_gap/p99'),
        '{:.1e} / {:.1e}'),
    Row('retargeting: Allegro right, DexPilot, solve per frame (median / p99)', 'bench_retargeting.json',
        _ms('dexpilot/ours/time_ms'), '{:.2f} / {:.2f} ms'),
    Row('retargeting: Allegro right, vector, mean keypoint-vector error', 'bench_retargeting.json',
        ('vector/ours/mean_error_m',), '{:.4f} m'),
    Row('retargeting: `retargeting_node.on_hand`, whole callback in process (median / p99)',
        'bench_retargeting.json', _ms('node/on_hand_ms'), '{:.2f} / {:.2f} ms'),
    Row('retargeting: node overhead around the solve (median)', 'bench_retargeting.json',
        ('node/overhead_ms_median',), '{:.2f} ms'),
    Row('retargeting: parallel gripper, distance, solve per frame (median / p99)', 'bench_retargeting.json',
        ('per_hand/parallel_gripper/median_ms', 'per_hand/parallel_gripper/p99_ms'), '{:.2f} / {:.2f} ms'),
    Row('motion: UR5 + Allegro, cycle time, teleop workload (median / p99)', 'bench_motion.json',
        _ms('cycle_ms/ur5_allegro'), '{:.2f} / {:.2f} ms', (None, ('<=', 2.0))),
    Row('motion: UR5 + Allegro, cycle time, teleop workload, intrinsic (min of two runs per cycle, p99)',
        'bench_motion.json', ('cycle_ms_intrinsic/ur5_allegro/p99',), '{:.2f} ms', (('<=', 2.0),)),
    Row('motion: UR5 + Allegro, cycle time, adversarial targets (median / p99)', 'bench_motion.json',
        _ms('cycle_ms_adversarial/ur5_allegro'), '{:.2f} / {:.2f} ms'),
    Row('motion: xArm7 + Allegro, cycle time, teleop workload (median / p99)', 'bench_motion.json',
        _ms('cycle_ms/xarm7_allegro'), '{:.2f} / {:.2f} ms', (None, ('<=', 2.0))),
    Row('motion: xArm7 + Allegro, cycle time, teleop workload, intrinsic (p99)', 'bench_motion.json',
        ('cycle_ms_intrinsic/xarm7_allegro/p99',), '{:.2f} ms', (('<=', 2.0),)),
    Row('motion: xArm7 + Allegro, cycle time, adversarial targets (median / p99)', 'bench_motion.json',
        _ms('cycle_ms_adversarial/xarm7_allegro'), '{:.2f} / {:.2f} ms'),
    Row('motion: joint limit / collision margin violations (all commands, both workloads)', 'bench_motion.json',
        ('limit_violations', 'margin_violations'), '{} / {}', (('==', 0), ('==', 0))),
    Row('motion: `motion_node` command rate over DDS, default scheduler', 'bench_motion.json',
        ('rate_hz_detail/default/rate_hz',), '{:.1f} Hz', (('>=', 118.8),)),
    Row('motion: `motion_node` command rate over DDS, `realtime_priority: 20` (SCHED_FIFO)', 'bench_motion.json',
        ('rate_hz_detail/sched_fifo_20/rate_hz',), '{:.1f} Hz', (('>=', 118.8),)),
    Row('sim: physics step, one UR5 + Allegro (median / p99)', 'bench_sim.json', _ms('step_ms/one_robot'),
        '{:.2f} / {:.2f} ms'),
    Row('sim: physics step, relocate scene (median / p99)', 'bench_sim.json', _ms('step_ms/relocate'),
        '{:.2f} / {:.2f} ms'),
    Row('sim: physics step, handover scene, two robots (median / p99)', 'bench_sim.json', _ms('step_ms/two_robots'),
        '{:.2f} / {:.2f} ms'),
    Row('sim: real-time factor of `sim_bridge` unpaced (one robot / relocate / handover)', 'bench_sim.json',
        ('real_time_factor/one_robot', 'real_time_factor/relocate', 'real_time_factor/two_robots'),
        '{:.1f} / {:.1f} / {:.1f}', (('>=', 1.0), ('>=', 1.0), ('>=', 1.0))),
    Row('sim: joint states received, paced, one robot', 'bench_sim.json', ('joint_states_hz/one_robot/robot0',),
        '{:.1f} Hz', (('>=', 100.0),)),
    Row('sim: joint states received, paced, handover (robot0 / robot1)', 'bench_sim.json',
        ('joint_states_hz/two_robots/robot0', 'joint_states_hz/two_robots/robot1'), '{:.1f} / {:.1f} Hz',
        (('>=', 100.0), ('>=', 100.0))),
    Row('fusion: node work per fused frame without DDS, 2 cameras (median / p99)', 'bench_fusion.json',
        _ms('fuse_ms_by_cameras/2_cameras'), '{:.2f} / {:.2f} ms', (('<=', 0.3), None)),
    Row('fusion: node work per fused frame without DDS, 3 cameras (median / p99)', 'bench_fusion.json',
        _ms('fuse_ms_by_cameras/3_cameras'), '{:.2f} / {:.2f} ms'),
    Row('fusion: self-calibration error after 50 frames, 2 cameras, worst camera (mean / max over seeds)',
        'bench_fusion.json',
        ('calibration_error_deg_detail/2_cameras/mean', 'calibration_error_deg_detail/2_cameras/max'),
        '{:.2f} / {:.2f} deg', (('<=', 2.0), None)),
    Row('fusion: self-calibration error after 50 frames, 3 cameras (mean / max over seeds)', 'bench_fusion.json',
        ('calibration_error_deg_detail/3_cameras/mean', 'calibration_error_deg_detail/3_cameras/max'),
        '{:.2f} / {:.2f} deg', (('<=', 2.0), None)),
    Row('fusion: self-calibration error, 2 cameras, an outlier frame every 4th (mean over seeds)',
        'bench_fusion.json', ('calibration_error_deg/2_cameras_outliers',), '{:.2f} deg', (('<=', 2.0),)),
    Row('fusion: self-calibration through the real detector on the rendered operator, stereo RGB-D / RGB only',
        'bench_fusion.json', ('calibration_error_deg_real_detector/stereo_rgbd',
                              'calibration_error_deg_real_detector/stereo_rgb'), '{:.1f} / {:.1f} deg',
        (('<=', 2.0), ('<=', 2.0))),
    Row('fusion: fused wrist error minus the best single camera under occlusion, 2 / 3 cameras (mean)',
        'bench_fusion.json', ('fused_vs_best_single_mm/2_cameras', 'fused_vs_best_single_mm/3_cameras'),
        '{:+.1f} / {:+.1f} mm', (('<=', 10.0), ('<=', 10.0))),
    Row('fusion: largest step error at a camera switch, fusion / naive absolute switching', 'bench_fusion.json',
        ('switch_jump_mm_max', 'naive_switch_jump_mm_max'), '{:.1f} / {:.1f} mm', (('<=', 10.0), None)),
    Row('safety: largest forwarded command step / allowed step at the driver, quiet / 4 busy processes',
        'bench_safety.json', ('max_step_ratio/quiet', 'max_step_ratio/loaded'), '{:.3f} / {:.3f}',
        (('<=', 1.0), ('<=', 1.0))),
    Row('safety: commands over a position, velocity or acceleration limit at the driver, quiet / loaded',
        'bench_safety.json', ('limit_violations/quiet', 'limit_violations/loaded'), '{} / {}', (('==', 0), ('==', 0))),
    Row('safety: bridge hold/resume cycles per minute of teleoperation, quiet / loaded', 'bench_safety.json',
        ('holds_per_minute/quiet', 'holds_per_minute/loaded'), '{:.1f} / {:.1f}'),
    Row('safety: joint states stop -> motion commands at rest, quiet / loaded', 'bench_safety.json',
        ('stale_state_stop_ms/quiet', 'stale_state_stop_ms/loaded'), '{:.0f} / {:.0f} ms'),
    Row('safety: commands at rest after one future-stamped message (0 = not latched), quiet / loaded',
        'bench_safety.json', ('future_stamp_recovery_s/quiet', 'future_stamp_recovery_s/loaded'),
        '{:.2f} / {:.2f} s'),
    Row('teleop success (synthetic operator in the loop, 1 RGB-D camera, lockstep): relocate, tuned seeds / '
        'held-out seeds (the command\'s --held-out-from sets)', 'bench_teleop_success.json',
        ('success_rate_tuned/relocate', 'success_rate_held_out/relocate'), '{:.0%} / {:.0%}',
        (('>=', 0.9), ('>=', 0.9))),
    Row('teleop success: relocate, re-grasps per held-out trial (mean; solved trials with a re-grasp)',
        'bench_teleop_success.json', ('regrasps_held_out/relocate/mean', 'regrasps_held_out/relocate/solved_after'),
        '{:.2f} ({})'),
    Row('teleop success: relocate, simulated time to success of the solved held-out trials (median / max)',
        'bench_teleop_success.json', ('time_to_success_s_held_out/relocate/median',
                                      'time_to_success_s_held_out/relocate/max'), '{:.1f} / {:.1f} s'),
    Row('teleop success: wall time of one relocate trial (median; at most 35 s of simulated time)',
        'bench_teleop_success.json',
        ('trial_wall_s/relocate/median',), '{:.0f} s', (('<=', 60.0),)),
    Row('export: demo-graph bag -> LeRobot v3.0 / v2.1 / robomimic, loaded by lerobot 0.4.4 / 0.3.3 / robomimic '
        '0.3.0: max |delivered joint positions - /robot0/joint_states at the frame stamps|', 'bench_export.json',
        ('joint_position_error_rad/lerobot', 'joint_position_error_rad/lerobot-0.3',
         'joint_position_error_rad/robomimic'),
        '{:.1e} / {:.1e} / {:.1e} rad', (('<=', 0.01), ('<=', 0.01), ('<=', 0.01))),
    Row('export: the same frames on the recorder\'s receive-time clock (the exporter\'s clock before the stamps)',
        'bench_export.json', ('receive_clock_error_rad',), '{:.2f} rad'),
    Row('export: max |delivered action - last /robot0/joint_command by joint name|, lerobot 0.4.4 / robomimic',
        'bench_export.json', ('action_error_rad/lerobot', 'action_error_rad/robomimic'), '{:.1e} / {:.1e} rad',
        (('<=', 1e-5), ('<=', 1e-5))),
    Row('imitation learning: relocate demonstrations through the teleoperation chain (synthetic operator, arm-hand '
        'ur5_allegro), successful of collected', 'bench_imitation.json',
        ('demos/relocate/arm_hand/count', 'demos/relocate/arm_hand/attempts'), '{} of {}', (('>=', 30), None)),
    Row('imitation learning: robomimic BC on them, relocate arm-hand success in the sim on unseen seeds, mean / std '
        'over 3 training seeds (paper: 70 %)', 'bench_imitation.json',
        ('success_rate/relocate/arm_hand/mean', 'success_rate/relocate/arm_hand/std',
         'success_rate/relocate/arm_hand/trials'), '{:.1f} / {:.1f} % ({} trials per seed)',
        (('>=', 70.0), None, None)),
    Row('imitation learning: robomimic BC training time per seed, 2 CPU cores (mean)', 'bench_imitation.json',
        ('train_s/relocate/arm_hand/mean',), '{:.0f} s'),
    Row('browser operator: hand tracking in the `/operate` page, headless Chromium, software rendering, full / lite '
        'model', 'bench_browser.json', ('browser_fps/full', 'browser_fps/lite'), '{:.1f} / {:.1f} fps'),
    Row('browser operator: capture in the page -> HandDetection received over DDS, full model (median / p99)',
        'bench_browser.json', _ms('browser_to_server_ms/full'), '{:.0f} / {:.0f} ms'),
    Row('browser operator: capture in the page -> HandDetection received over DDS, lite model (median / p99)',
        'bench_browser.json', _ms('browser_to_server_ms/lite'), '{:.0f} / {:.0f} ms'),
    Row('browser operator: frames the page sent that were not published, full / lite model',
        'bench_browser.json', ('frames_lost/full', 'per_model/full/frames_sent', 'frames_lost/lite',
                               'per_model/lite/frames_sent'), '{} of {} / {} of {}'),
    Row('end to end, the `make demo` graph with everything running (one operator): capture -> first joint '
        'command (median / p99)', 'bench_e2e.json', _ms('e2e_latency_ms/one_operator'), '{:.1f} / {:.1f} ms',
        (('<=', 30.0), ('<=', 60.0))),
    Row('end to end: age of the target the robot moves toward (capture time of the newest operator data behind '
        'each joint command; median / p99)', 'bench_e2e.json', _ms('target_age_ms/one_operator'),
        '{:.1f} / {:.1f} ms', (('<=', 45.0), None)),
    Row('end to end: camera frames the detector processed', 'bench_e2e.json',
        ('frames_processed_min/one_operator',), '{:.2f}', (('>=', 0.97),)),
    Row('end to end: CPU of the whole graph (100 = one core)', 'bench_e2e.json', ('cpu_percent/one_operator/total',),
        '{:.0f} %', (('<=', 120.0),)),
)


# ----------------------------------------------------------------------------- reading the JSON

def lookup(data: dict, key: str):
    """The value at a '/'-separated key path; KeyError naming the missing part."""
    node = data
    for part in key.split('/'):
        if not isinstance(node, dict) or part not in node:
            raise KeyError(f'{key!r}: no {part!r}')
        node = node[part]
    return node


def load(json_dir: Path, name: str) -> dict:
    path = json_dir / name
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise SystemExit(f'{path}: missing (run: {Path(__file__).name} measure {Path(name).stem}.py ...)') from None


def judge(value, target: tuple[str, float]) -> bool:
    """``value`` against ``target``; None (not measured, e.g. a calibration that did not finish) is not met."""
    op, threshold = target
    if value is None:
        return False
    return {'<=': value <= threshold, '<': value < threshold, '>=': value >= threshold,
            '==': value == threshold}[op]


def conditions(recorded: dict) -> str:
    la = recorded['loadavg_1min']
    return (f"{recorded['processor']}, {recorded['cpu_count']} cores; load {la['min']:.1f}-{la['max']:.1f}; "
            f"{recorded['date_utc'][:10]}")


def cell(text: str) -> str:
    return text.replace('|', '\\|')


def render(json_dir: Path = JSON_DIR, rows: tuple[Row, ...] = ROWS) -> str:
    """The whole document, from the JSON files the rows name."""
    data = {name: load(json_dir, name) for name in dict.fromkeys(r.file for r in rows)}
    lines = [
        '# Measured numbers',
        '',
        '<!-- generated by test/bench/write_benchmarks_md.py from docs/benchmarks/*.json: do not edit by hand -->',
        '',
        'Every figure below comes from a benchmark script in `test/bench/`, run with the command in its row; the',
        'script wrote the JSON file named in the row, and the value is the key given there. The load is the',
        "machine's 1-minute load average sampled during the run (min-max): the machine is shared, so absolute",
        'times follow the load; ratios measured side by side within one run are the reliable part. Targets are',
        'the requirements each module is specified against (one per judged value, in the order of the values);',
        '`met` is computed from the value.',
        '',
        'To re-measure one benchmark and regenerate this file:',
        '',
        '```bash',
        '.venv/bin/python test/bench/write_benchmarks_md.py measure bench_motion.py --rate-duration 30',
        '.venv/bin/python test/bench/write_benchmarks_md.py write',
        '```',
        '',
        '| what | value | target | met | command | source (file: key) | machine, load, date |',
        '|---|---|---|---|---|---|---|',
    ]
    for r in rows:
        d = data[r.file]
        values = [lookup(d, k) for k in r.keys]
        targets = r.targets or (None,) * len(r.keys)
        if len(targets) != len(r.keys):
            raise ValueError(f'{r.what}: {len(targets)} targets for {len(r.keys)} keys')
        judged = [(v, t) for v, t in zip(values, targets) if t is not None]
        target = ' / '.join(f'{t[0]} {t[1]:g}' for _, t in judged) or '-'
        met = ' / '.join('yes' if judge(v, t) else 'no' for v, t in judged) or '-'
        common = os.path.commonprefix([k.rsplit('/', 1)[0] + '/' for k in r.keys]) if len(r.keys) > 1 else ''
        keys = ', '.join(f'`{k[len(common):]}`' for k in r.keys)
        source = f'`{r.file}`: ' + (f'`{common.rstrip("/")}/` {keys}' if common else keys)
        rec = d['recorded']
        command = rec['command']
        shown = r.fmt.format(*(math.nan if v is None else v for v in values))
        lines.append(f'| {cell(r.what)} | {cell(shown)} | {target} | {met} | `{cell(command)}` '
                     f'| {cell(source)} | {cell(conditions(rec))} |')
    if 'bench_e2e.json' in data:
        lines += ['', *e2e_table(data['bench_e2e.json'])]
    lines += ['', *NOT_REMEASURED, '']
    return '\n'.join(lines)


def e2e_table(d: dict) -> list[str]:
    """CPU per node of the demo graph (one operator) before a change and after it, beside the scheduling
    setups of the same run, with the latency figures of each column (``bench_e2e.json``)."""
    cols = [(name, d) for name in d['cpu_percent']]
    before = d.get('before')
    if before is not None:
        cols.insert(0, ('one_operator', before))

    def setup(name: str) -> str:
        parts = [f'{k}:={v}' for k, v in d.get('graph_args', {}).get(name, {}).items()]
        return name + (f" ({', '.join(parts)})" if parts else '')

    heads = ([f"before: {before['label']}"] if before is not None else []) + [setup(n) for n in d['cpu_percent']]
    nodes = list(dict.fromkeys(n for name, src in cols for n in src['cpu_percent'][name] if n != 'total'))

    def num(value, fmt: str) -> str:
        return '-' if value is None else fmt.format(value)

    def row(label: str, get, fmt: str) -> str:
        out = []
        for name, src in cols:
            try:
                out.append(num(get(src, name), fmt))
            except (KeyError, TypeError):
                out.append('-')
        return f'| {cell(label)} | ' + ' | '.join(out) + ' |'

    rec = d['recorded']
    lines = ['## End to end: CPU per node (% of one core), before / after, and scheduling', '',
             f"`{cell(rec['command'])}`: one {d['duration_s']:g} s window per setup, in the order of the columns, "
             f'{conditions(rec)}.'
             + (f" The before column is an earlier run of the same benchmark ({conditions(before['recorded'])})."
                if before is not None and before.get('recorded') else ''),
             'CPU per node is CPU-seconds per wall second of the node\'s process (psutil, user + system): the robust',
             'figure on a shared machine; the latency figures below it follow the load of the other work.', '',
             '| node | ' + ' | '.join(cell(h) for h in heads) + ' |', '|---|' + '---|' * len(cols)]
    for n in nodes:
        lines.append(row(n, lambda src, name, n=n: src['cpu_percent'][name][n], '{:.1f}'))
    lines.append(row('**total**', lambda src, name: src['cpu_percent'][name]['total'], '**{:.0f}**'))
    lines.append(row('e2e median / p99 (ms)', lambda src, name: (src['e2e_latency_ms'][name]['median'],
                                                                 src['e2e_latency_ms'][name]['p99']),
                     '{0[0]:.1f} / {0[1]:.1f}'))
    lines.append(row('target age median (ms)', lambda src, name: src['target_age_ms'][name]['median'], '{:.1f}'))
    lines.append(row('frames processed', lambda src, name: min(src['frames_processed_ratio'][name].values()),
                     '{:.2f}'))
    lines.append(row('viewer scene updates (Hz)', lambda src, name: src['rates_hz'][name]['/web_viewer'], '{:.1f}'))
    return lines


NOT_REMEASURED = (
    '## Benchmarks without a committed result',
    '',
    'These measure whole graphs (many processes, minutes each) and have no JSON file here; run them on a quiet',
    'machine with `--json PATH`, add the file to `docs/benchmarks/` and rows to `ROWS` in the generator.',
    '',
    '| benchmark | what it measures | command |',
    '|---|---|---|',
    '| end to end, other setups | the table above for the full model, two operators, bimanual, composition '
    '(`--setups one_operator_full two_operators bimanual one_operator_composed`) '
    '| `.venv/bin/python test/bench/bench_e2e.py --duration 60 --setups one_operator_full two_operators` |',
    '| camera configurations | wrist position / rotation error, frames with a fused hand, re-acquisitions and task '
    'success for 1 RGB, 1 RGB-D and 2 fused RGB-D cameras on the scripted `relocate` motion (the paper\'s Table V) '
    '| `.venv/bin/python test/bench/bench_camera_study.py --runs 3` |',
    '| web viewer | scene updates per second with one and two robots, scene and browser latency, page load, '
    'viewer CPU, the 120 Hz control rate with and without viewer and browser '
    '| `.venv/bin/python test/bench/bench_web.py` |',
)


# ----------------------------------------------------------------------------- measuring

def measure(script: str, args: list[str], json_dir: Path = JSON_DIR) -> Path:
    """Run one benchmark script, writing its JSON into json_dir, and add the ``recorded`` object to it."""
    path = BENCH_DIR / script
    if not path.is_file() or not path.name.startswith('bench_'):
        raise SystemExit(f'{path}: not a benchmark script')
    out = json_dir / f'{path.stem}.json'
    cmd = [sys.executable, str(path.relative_to(REPO)), *args, '--json', str(out.relative_to(REPO))]
    shown = shlex.join(['.venv/bin/python', *cmd[1:]])
    samples = [os.getloadavg()[0]]
    done = threading.Event()

    def sample():
        while not done.wait(1.0):
            samples.append(os.getloadavg()[0])

    sampler = threading.Thread(target=sample, daemon=True)
    start = time.time()
    sampler.start()
    try:
        rc = subprocess.run(cmd, cwd=REPO).returncode
    finally:
        done.set()
        sampler.join()
    if rc != 0:
        raise SystemExit(f'{shown}: exit code {rc}')
    result = json.loads(out.read_text())
    result['recorded'] = {
        'command': shown,
        'date_utc': datetime.datetime.fromtimestamp(start, datetime.timezone.utc).isoformat(timespec='seconds'),
        'duration_s': round(time.time() - start, 1),
        'processor': platform.processor() or platform.machine(),
        'cpu_count': os.cpu_count(),
        'loadavg_1min': {'start': samples[0], 'min': min(samples), 'max': max(samples), 'end': samples[-1]},
    }
    out.write_text(json.dumps(result, indent=2, default=float) + '\n')
    print(f'recorded {out.relative_to(REPO)} (load {min(samples):.1f}-{max(samples):.1f})')
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    sub = ap.add_subparsers(dest='action', required=True)
    m = sub.add_parser('measure', help='run a benchmark script and keep its JSON in docs/benchmarks/')
    m.add_argument('script', help='e.g. bench_sim.py')
    m.add_argument('args', nargs=argparse.REMAINDER, help="the script's own options (not --json)")
    sub.add_parser('write', help='write docs/benchmarks.md')
    sub.add_parser('check', help='exit 1 if docs/benchmarks.md differs from what write would produce')
    a = ap.parse_args(argv)
    if a.action == 'measure':
        measure(a.script, a.args)
        return 0
    text = render()
    if a.action == 'write':
        DOC.write_text(text)
        print(f'wrote {DOC.relative_to(REPO)}')
        return 0
    if DOC.read_text() != text:
        print(f'{DOC.relative_to(REPO)} differs from the JSON files; run: {Path(__file__).name} write')
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
