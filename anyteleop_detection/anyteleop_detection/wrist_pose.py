"""Wrist pose in the camera optical frame from one detection (pure numpy/OpenCV, no rclpy).

Inputs common to both estimators:

* ``keypoints_wrist`` (21, 3): the hand's metric keypoints in its wrist frame
  (from MediaPipe's world landmarks, ``anyteleop_core.hand.to_wrist_frame``);
* ``uv`` (21, 2): the image keypoints, pixels, corner origin;
* ``intrinsics``: :class:`anyteleop_detection.camera_model.CameraIntrinsics`.

Output: :class:`WristPose` with ``T`` (4x4), the wrist frame's pose in the
camera optical frame (``p_cam = T @ p_wrist``).

:class:`RgbdWristPose` back-projects robust keypoint depths and fits a rigid
transform with iterative outlier rejection. :class:`RgbWristPose` takes the
orientation from the local keypoints (MediaPipe's camera-aligned world
landmarks), solves the translation by linear perspective-n-point with that
rotation, refines rotation and translation by Levenberg-Marquardt on the
reprojection error, and falls back to a weak-perspective (hand-size) estimate.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from anyteleop_core.hand import NUM_KEYPOINTS, WRIST, palm_length, to_wrist_frame
from anyteleop_core.transforms import make_transform, rigid_fit, rotation_angle_deg
from anyteleop_detection.camera_model import PIXEL_CENTER_OFFSET, CameraIntrinsics
from anyteleop_detection.depth import DepthLookup

#: wrist, thumb CMC and the four finger MCPs
PALM_MASK = np.isin(np.arange(NUM_KEYPOINTS), (0, 1, 5, 9, 13, 17))
#: depth of each joint centre below the skin the depth camera sees at the keypoint's pixel, as a fraction of
#: the palm length (a larger hand is thicker): the wrist about a quarter of the palm length, the MCPs 0.14-0.18,
#: the fingertips 0.06-0.08. Chosen on the tuned renders of ``test/bench/bench_hand_pose.py`` only: per
#: keypoint, the median over its pose runs of the true joint depth minus the depth looked up at MediaPipe's
#: landmark, divided by the true palm length (77.3 mm)
SURFACE_DEPTH_PER_PALM = np.array([0.263, 0.185, 0.177, 0.138, 0.062, 0.179, 0.113, 0.101, 0.076, 0.162, 0.101,
                                   0.091, 0.074, 0.153, 0.094, 0.087, 0.076, 0.142, 0.091, 0.089, 0.069])


#: the palm landmarks: wrist, thumb CMC, index / middle / ring / little-finger MCPs
PALM_INDICES = np.flatnonzero(PALM_MASK)


def scale_to_palm_length(keypoints_wrist: np.ndarray, palm_length_m: float) -> np.ndarray:
    """Wrist-frame keypoints scaled so that |wrist - middle MCP| is ``palm_length_m`` (the operator's hand size).

    MediaPipe's metric landmarks describe one fixed hand size: with the
    operator's palm length the RGB-only PnP puts the hand at the right
    distance and retargeting sees the operator's proportions.
    """
    kw = np.asarray(keypoints_wrist, dtype=float)
    pl = palm_length(kw)
    if not palm_length_m > 0 or not pl > 1e-6:
        return kw
    return kw * (palm_length_m / pl)


def similarity_scale(src: np.ndarray, dst: np.ndarray) -> float:
    """The scale s of the least-squares similarity transform dst ~ s R src + t (Umeyama)."""
    src = np.asarray(src, dtype=float)
    dst = np.asarray(dst, dtype=float)
    T = rigid_fit(src, dst)
    a = src - src.mean(axis=0)
    b = dst - dst.mean(axis=0)
    den = float(np.sum(a * a))
    return float(np.sum(b * (a @ T[:3, :3].T)) / den) if den > 1e-12 else math.nan


@dataclasses.dataclass
class HandSizeEstimator:
    """The operator's palm length (m) from RGB-D frames.

    Per frame, the similarity scale between MediaPipe's metric palm landmarks
    (wrist, thumb CMC, four MCPs) and their depth-measured positions (the
    RGB-D fit's inliers; at least ``min_palm_points``), times MediaPipe's palm
    length; the estimate is the median over the last ``window`` frames, once
    ``min_frames`` were seen.
    """
    min_frames: int = 15
    window: int = 300
    min_palm_points: int = 5
    #: a frame whose palm length is outside this range (m) is ignored
    plausible_m: tuple[float, float] = (0.04, 0.14)

    def __post_init__(self) -> None:
        self._samples: list[float] = []
        self._palms: list[np.ndarray] = []

    def add(self, keypoints_wrist: np.ndarray, points_camera: np.ndarray, inliers: np.ndarray,
            handedness: str = 'right') -> bool:
        idx = PALM_INDICES[np.asarray(inliers, dtype=bool)[PALM_INDICES]]
        if len(idx) < self.min_palm_points:
            return False
        kw = np.asarray(keypoints_wrist, dtype=float)
        s = similarity_scale(kw[idx], np.asarray(points_camera, dtype=float)[idx])
        value = s * palm_length(kw)
        if not (math.isfinite(value) and self.plausible_m[0] <= value <= self.plausible_m[1]):
            return False
        self._samples.append(value)
        del self._samples[:-self.window]
        if len(idx) == len(PALM_INDICES):
            try:
                measured, _ = to_wrist_frame(points_camera, handedness)
            except ValueError:
                return True
            self._palms.append(measured[PALM_INDICES])
            del self._palms[:-self.window]
        return True

    def __len__(self) -> int:
        return len(self._samples)

    def palm_length_m(self) -> float:
        """The estimate, NaN until ``min_frames`` frames were added."""
        if len(self._samples) < self.min_frames:
            return math.nan
        return float(np.median(self._samples))

    def palm_template(self) -> np.ndarray | None:
        """The operator's palm shape: (6, 3) wrist-frame positions of the palm landmarks (``PALM_INDICES``),
        the per-coordinate median of the depth-measured palms with all six points inliers, each in its own
        three-point wrist frame; None until ``min_frames`` such frames were added."""
        if len(self._palms) < self.min_frames:
            return None
        return np.median(np.stack(self._palms), axis=0)


def palm_refine(T0: np.ndarray, palm_template: np.ndarray, uv: np.ndarray, intrinsics: CameraIntrinsics,
                R_reference: np.ndarray, gate_deg: float, sigma_px: float = 1.0, z: np.ndarray | None = None,
                inliers: np.ndarray | None = None, sigma_depth_m: float = 0.006) -> tuple[np.ndarray, bool]:
    """The palm fit: the pose of the operator's palm shape (``palm_template``, (6, 3) in the wrist frame) that
    best explains the palm landmarks' image points (and, with ``z``, their depths), from ``T0``.

    The palm is the rigid part of the hand: fingers, whose shape MediaPipe
    gets least right, do not pull the rotation. Kept only when its rotation
    is within ``gate_deg`` of ``R_reference`` (the all-keypoint estimate): a
    palm fit that far off has corrupted palm landmarks (occluded, edge-on).
    Returns ``(T, used)``.
    """
    idx = PALM_INDICES
    zi = None if z is None else np.asarray(z, dtype=float)[idx]
    inl = None
    if zi is not None:
        inl = np.isfinite(zi) & (np.ones(len(idx), bool) if inliers is None else np.asarray(inliers, bool)[idx])
        zi = np.where(inl, zi, 0.0)
    T, improved = refine_pose(T0, np.asarray(palm_template, dtype=float), np.asarray(uv, dtype=float)[idx],
                              intrinsics, sigma_px, zi, inl, sigma_depth_m, iterations=10)
    if not improved or rotation_angle_deg(T[:3, :3], R_reference) > gate_deg:
        return T0, False
    return T, True


@dataclasses.dataclass
class WristPose:
    T: np.ndarray                      # 4x4, wrist frame in the camera optical frame
    method: str                        # 'rgbd', 'pnp', 'pnp_linear', 'weak_perspective'
    inliers: np.ndarray | None = None  # (21,) bool, RGB-D: keypoints whose depth agreed
    points_camera: np.ndarray | None = None  # (21, 3) RGB-D: measured (inliers) / fitted (others)
    residual_m: float = math.nan       # RGB-D: RMS 3D residual of the inliers
    reprojection_px: float = math.nan  # RMS reprojection error of the 21 keypoints
    quality: float = 1.0               # 0..1 (RGB-D: inlier fraction; RGB: from reprojection)
    palm_fit: bool = False             # the rotation is the palm fit's (``palm_refine``)


def reprojection_rms(T: np.ndarray, keypoints_wrist: np.ndarray, uv: np.ndarray,
                     intrinsics: CameraIntrinsics) -> float:
    P = keypoints_wrist @ T[:3, :3].T + T[:3, 3]
    if np.any(P[:, 2] <= 1e-6):
        return math.inf
    return float(np.sqrt(np.mean(np.sum((intrinsics.project(P) - uv) ** 2, axis=1))))


def _spread_ok(points: np.ndarray, min_extent: float) -> bool:
    """At least two directions with extent >= min_extent (not collinear / a single cluster)."""
    if len(points) < 3:
        return False
    s = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    return bool(s[1] / math.sqrt(len(points)) >= min_extent)


@dataclasses.dataclass
class RgbdWristPose:
    """Rigid fit of the wrist-frame keypoints to back-projected depth, rejecting disagreeing keypoints."""
    lookup: DepthLookup = dataclasses.field(default_factory=DepthLookup)
    #: added to the looked-up depth of each keypoint (skin surface -> joint centre), times the palm length of
    #: the keypoints (the operator's when known: ``scale_to_palm_length``)
    surface_depth_per_palm: np.ndarray = dataclasses.field(default_factory=lambda: SURFACE_DEPTH_PER_PALM.copy())
    #: a keypoint whose 3D residual exceeds max(outlier_m, outlier_k * median) is rejected
    outlier_m: float = 0.015
    outlier_k: float = 3.0
    #: keypoints farther than this from the median hand depth are rejected before fitting
    max_hand_depth_spread: float = 0.25
    min_inliers: int = 6
    iterations: int = 5
    #: refine the rigid fit on reprojection + depth errors, each weighted by its noise
    refine: bool = True
    sigma_px: float = 3.0
    sigma_depth_m: float = 0.006
    #: wrist position = the measured wrist keypoint when its depth is valid and within this of the fit
    measured_wrist: bool = True
    measured_wrist_max_m: float = 0.03
    #: palm fit (``palm_refine``) of the rotation; kept within this of the all-keypoint fit (deg)
    palm_fit: bool = True
    palm_gate_deg: float = 25.0
    #: with a palm fit, the wrist position is the palm fit's (instead of the measured wrist keypoint)
    palm_position: bool = True

    def estimate(self, keypoints_wrist: np.ndarray, uv: np.ndarray, depth_m: np.ndarray,
                 intrinsics: CameraIntrinsics, palm_template: np.ndarray | None = None) -> WristPose | None:
        """None when too few keypoints have consistent depth. ``palm_template``: the operator's palm shape
        ((6, 3), ``HandSizeEstimator.palm_template``); None: no palm fit (MediaPipe's palm is not the operator's)."""
        kw = np.asarray(keypoints_wrist, dtype=float).reshape(NUM_KEYPOINTS, 3)
        z = self.lookup(depth_m, uv)
        valid = np.isfinite(z)
        if valid.sum() < self.min_inliers:
            return None
        zmed = float(np.median(z[valid]))
        valid &= np.abs(np.where(valid, z, zmed) - zmed) <= self.max_hand_depth_spread
        z = z + np.broadcast_to(self.surface_depth_per_palm, z.shape) * palm_length(kw)
        P = intrinsics.backproject(uv, np.where(valid, z, 1.0))
        # seed with the palm (rarely self-occluded), then admit the fingers that agree with it
        inl = valid & PALM_MASK
        if inl.sum() < 4 or not _spread_ok(kw[inl], 0.01):
            inl = valid.copy()
        T = None
        for _ in range(self.iterations):
            if inl.sum() < 3 or not _spread_ok(kw[inl], 0.01):
                return None
            T = rigid_fit(kw[inl], P[inl])
            res = np.linalg.norm(kw @ T[:3, :3].T + T[:3, 3] - P, axis=1)
            thr = max(self.outlier_m, self.outlier_k * float(np.median(res[inl])))
            new = valid & (res <= thr)
            if np.array_equal(new, inl):
                break
            inl = new
        if T is None or inl.sum() < self.min_inliers or not _spread_ok(kw[inl], 0.01):
            return None
        T = rigid_fit(kw[inl], P[inl])
        if self.refine:
            T, _ = refine_pose(T, kw, uv, intrinsics, self.sigma_px, z, inl, self.sigma_depth_m)
        fitted = kw @ T[:3, :3].T + T[:3, 3]
        res = np.linalg.norm(fitted - P, axis=1)
        pts = np.where(inl[:, None], P, fitted)
        palm_used = False
        if self.palm_fit and palm_template is not None and inl[PALM_INDICES].sum() >= 3:
            T0 = rigid_fit(palm_template[inl[PALM_INDICES]], P[PALM_INDICES][inl[PALM_INDICES]])
            T_palm, palm_used = palm_refine(T0, palm_template, uv, intrinsics, T[:3, :3], self.palm_gate_deg,
                                            self.sigma_px, z, inl, self.sigma_depth_m)
            if palm_used:
                T = make_transform(T_palm[:3, :3], T[:3, 3])
        if palm_used and self.palm_position:
            # the operator's palm placed on the six palm landmarks (image and depth): MediaPipe's wrist
            # landmark is its least precise palm landmark, the MCPs pin the position too
            T[:3, 3] = T_palm[:3, 3]
        elif self.measured_wrist and valid[WRIST] and res[WRIST] < self.measured_wrist_max_m:
            # the wrist frame's origin IS the wrist keypoint: where depth sees it, take it; the fitted
            # position inherits MediaPipe's 3D shape error (docs/detection.md: 19 -> 11 mm median)
            T = T.copy()
            T[:3, 3] = P[WRIST]
        return WristPose(T, 'rgbd', inl, pts, float(np.sqrt(np.mean(res[inl] ** 2))),
                         reprojection_rms(T, kw, uv, intrinsics), float(inl.mean()), palm_used)


def refine_pose(T0: np.ndarray, kw: np.ndarray, uv: np.ndarray, intrinsics: CameraIntrinsics,
                sigma_px: float, z: np.ndarray | None = None, inliers: np.ndarray | None = None,
                sigma_depth_m: float = 0.006, iterations: int = 8) -> tuple[np.ndarray, bool]:
    """Levenberg-Marquardt on the reprojection error of all keypoints (and, with ``z``, the depth error
    of the ``inliers``), each residual divided by its noise (``sigma_px``, ``sigma_depth_m``).

    With depth: the rigid fit weighs lateral and depth errors alike although
    image keypoints are far more precise laterally than a depth camera is
    along its axis; this joint refinement weighs each by its own noise.
    Returns ``(T, improved)``; T0 unchanged when the cost does not drop or a
    point would end up behind the camera.
    """
    import cv2
    obj = kw.reshape(-1, 1, 3).astype(np.float64)
    img = (uv - PIXEL_CENTER_OFFSET).reshape(-1).astype(np.float64)
    K = intrinsics.K
    D = intrinsics.D if intrinsics.has_distortion else np.zeros(0)
    idx = np.flatnonzero(inliers) if z is not None else np.zeros(0, dtype=int)

    def residuals(rvec, tvec, with_jac):
        proj, jac = cv2.projectPoints(obj, rvec, tvec, K, D)
        r_img = (proj.reshape(-1) - img) / sigma_px
        if not len(idx):
            return r_img, (jac[:, :6] / sigma_px if with_jac else None)
        R, jR = cv2.Rodrigues(rvec)
        r_z = (kw[idx] @ R[2] + tvec[2] - z[idx]) / sigma_depth_m
        if not with_jac:
            return np.concatenate([r_img, r_z]), None
        J_z = np.zeros((len(idx), 6))
        J_z[:, :3] = kw[idx] @ jR[:, 6:9].T
        J_z[:, 5] = 1.0
        return np.concatenate([r_img, r_z]), np.vstack([jac[:, :6] / sigma_px, J_z / sigma_depth_m])

    rvec = cv2.Rodrigues(T0[:3, :3])[0].reshape(3)
    tvec = T0[:3, 3].astype(np.float64).copy()
    r, J = residuals(rvec, tvec, True)
    cost0 = cost = float(r @ r)
    lam = 1e-3
    for _ in range(iterations):
        H = J.T @ J
        g = J.T @ r
        try:
            step = -np.linalg.solve(H + lam * np.diag(np.diag(H) + 1e-9), g)
        except np.linalg.LinAlgError:
            break
        rv2, tv2 = rvec + step[:3], tvec + step[3:]
        r2, _ = residuals(rv2, tv2, False)
        c2 = float(r2 @ r2)
        if c2 < cost:
            converged = cost - c2 < 1e-6 * cost
            rvec, tvec, cost, lam = rv2, tv2, c2, lam * 0.3
            if converged:
                break
            r, J = residuals(rvec, tvec, True)
        else:
            lam *= 10
    R = cv2.Rodrigues(rvec)[0]
    if not (cost < cost0 and np.all(np.isfinite(R)) and np.all(np.isfinite(tvec))
            and np.all(kw @ R[2] + tvec[2] > 0)):
        return T0, False
    return make_transform(R, tvec), True


def translation_given_rotation(R: np.ndarray, keypoints_wrist: np.ndarray, xn: np.ndarray,
                               weights: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """Linear PnP for a known rotation: the t minimising the algebraic reprojection error.

    For each point Q = R p: Q_x + t_x - x_n (Q_z + t_z) = 0 and the same for y.
    Returns (t, condition number of the system).
    """
    Q = keypoints_wrist @ R.T
    n = len(Q)
    A = np.zeros((2 * n, 3))
    b = np.zeros(2 * n)
    A[0::2, 0] = 1.0
    A[0::2, 2] = -xn[:, 0]
    A[1::2, 1] = 1.0
    A[1::2, 2] = -xn[:, 1]
    b[0::2] = xn[:, 0] * Q[:, 2] - Q[:, 0]
    b[1::2] = xn[:, 1] * Q[:, 2] - Q[:, 1]
    if weights is not None:
        w = np.repeat(np.sqrt(np.asarray(weights, dtype=float)), 2)
        A, b = A * w[:, None], b * w
    t, _, _, sv = np.linalg.lstsq(A, b, rcond=None)
    return t, float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf


def weak_perspective(R: np.ndarray, keypoints_wrist: np.ndarray, uv: np.ndarray,
                     intrinsics: CameraIntrinsics) -> np.ndarray | None:
    """Hand-size estimate of the translation: depth = f * metric size / image size.

    The size is the RMS distance of the keypoints from their centroid, in the
    image plane (pixels) and in the camera-aligned metric hand (x, y of R p).
    """
    Q = keypoints_wrist @ R.T
    xn = intrinsics.normalize(uv)
    if not np.all(np.isfinite(xn)):
        return None
    c2 = xn.mean(axis=0)
    s2 = math.sqrt(np.mean(np.sum((xn - c2) ** 2, axis=1)))
    c3 = Q.mean(axis=0)
    s3 = math.sqrt(np.mean(np.sum((Q[:, :2] - c3[:2]) ** 2, axis=1)))
    if s2 < 1e-6 or s3 < 1e-4:
        return None
    zc = s3 / s2
    centroid = np.array([c2[0] * zc, c2[1] * zc, zc])
    return centroid - c3


@dataclasses.dataclass
class RgbWristPose:
    """Wrist pose from the image keypoints and the metric local hand only."""
    refine: bool = True
    #: Levenberg-Marquardt iterations (3 reach the optimum to 0.01 px on the real video)
    refine_iterations: int = 3
    #: LM refinement is kept only if its rotation stays within this of the local orientation
    max_refine_deg: float = 45.0
    min_depth: float = 0.05
    max_depth: float = 5.0
    #: a fit whose RMS reprojection error exceeds this (pixels) counts as failed
    max_reprojection_px: float = 60.0
    #: reprojection error (px) at which the quality is 0.5
    quality_scale_px: float = 8.0
    #: palm fit (``palm_refine``) on the palm landmarks; kept within this of the local orientation (deg)
    palm_fit: bool = True
    palm_gate_deg: float = 25.0

    def estimate(self, keypoints_wrist: np.ndarray, R_local: np.ndarray, uv: np.ndarray,
                 intrinsics: CameraIntrinsics, palm_template: np.ndarray | None = None) -> WristPose | None:
        """``palm_template``: the operator's palm shape ((6, 3), metres; ``HandSizeEstimator.palm_template``);
        None: no palm fit (MediaPipe's palm is not the operator's)."""
        kw = np.asarray(keypoints_wrist, dtype=float).reshape(NUM_KEYPOINTS, 3)
        uv = np.asarray(uv, dtype=float).reshape(NUM_KEYPOINTS, 2)
        xn = intrinsics.normalize(uv)
        result = None
        if np.all(np.isfinite(xn)):
            t, cond = translation_given_rotation(R_local, kw, xn)
            if np.all(np.isfinite(t)) and cond < 1e6 and self.min_depth < t[2] < self.max_depth:
                T = make_transform(R_local, t)
                result = WristPose(T, 'pnp_linear', reprojection_px=reprojection_rms(T, kw, uv, intrinsics))
                if self.refine:
                    refined = self._refine(T, kw, uv, intrinsics)
                    if refined is not None and refined.reprojection_px <= result.reprojection_px:
                        result = refined
        if result is None or not result.reprojection_px <= self.max_reprojection_px:
            t = weak_perspective(R_local, kw, uv, intrinsics)
            if t is None or not np.all(np.isfinite(t)) or not self.min_depth < t[2] < self.max_depth:
                return None
            T = make_transform(R_local, t)
            result = WristPose(T, 'weak_perspective', reprojection_px=reprojection_rms(T, kw, uv, intrinsics))
        if self.palm_fit and palm_template is not None:
            T, used = palm_refine(result.T, palm_template, uv, intrinsics, R_local, self.palm_gate_deg)
            if used and self.min_depth < T[2, 3] < self.max_depth:
                result = WristPose(T, result.method, reprojection_px=reprojection_rms(T, kw, uv, intrinsics),
                                   palm_fit=True)
        e = result.reprojection_px
        result.quality = float(1.0 / (1.0 + (e / self.quality_scale_px) ** 2)) if math.isfinite(e) else 0.0
        return result

    def _refine(self, T0: np.ndarray, kw: np.ndarray, uv: np.ndarray,
                intrinsics: CameraIntrinsics) -> WristPose | None:
        T, improved = refine_pose(T0, kw, uv, intrinsics, sigma_px=1.0, iterations=self.refine_iterations)
        if not improved or not self.min_depth < T[2, 3] < self.max_depth:
            return None
        if rotation_angle_deg(T[:3, :3], T0[:3, :3]) > self.max_refine_deg:
            return None
        return WristPose(T, 'pnp', reprojection_px=reprojection_rms(T, kw, uv, intrinsics))
