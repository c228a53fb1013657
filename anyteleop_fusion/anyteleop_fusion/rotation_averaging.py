"""Robust averaging of rotations on SO(3) (pure numpy).

:func:`robust_rotation_average` estimates one rotation from many noisy
samples of it, some of which may be gross outliers (a detector that flipped
the palm, a wrong frame pairing):

1. start at the *medoid*: the sample with the smallest sum of geodesic
   distances to all others (all pairwise angles from one matrix product);
2. the geodesic L1 median by Weiszfeld iterations in the tangent space
   (robust: an outlier pulls with a unit force whatever its distance);
3. samples further than ``max(floor_deg, k * median residual)`` from the
   median are outliers (for isotropic Gaussian noise the residual angle is
   chi-distributed with 3 dof: its median is 1.54 sigma, so k = 2.5 puts the
   cut near 3.8 sigma);
4. the Karcher (geodesic L2) mean of the inliers, started from the median.

The reported residual is the RMS geodesic distance of the inliers to the
estimate (degrees): the spread of the per-frame estimates.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from anyteleop_core.transforms import project_to_so3, so3_exp, so3_log


@dataclass
class RotationAverage:
    R: np.ndarray                  # the estimate (3x3)
    inliers: np.ndarray            # bool (n,)
    residuals_deg: np.ndarray      # geodesic distance of every sample to R
    residual_deg: float            # RMS over the inliers
    threshold_deg: float           # the outlier cut that was applied

    @property
    def n_inliers(self) -> int:
        return int(self.inliers.sum())


def _as_stack(rotations) -> np.ndarray:
    Rs = np.asarray(rotations, dtype=float)
    if Rs.ndim != 3 or Rs.shape[1:] != (3, 3) or len(Rs) == 0:
        raise ValueError(f'expected a non-empty (n, 3, 3) array of rotations, got shape {Rs.shape}')
    return Rs


def angles_to(R: np.ndarray, Rs: np.ndarray) -> np.ndarray:
    """Geodesic angles (rad) between R and each of Rs, vectorised."""
    tr = np.einsum('ij,nij->n', R, Rs)
    return np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0))


def medoid(Rs: np.ndarray) -> int:
    """Index of the sample with the smallest sum of geodesic distances to the others."""
    F = Rs.reshape(len(Rs), 9)
    ang = np.arccos(np.clip((F @ F.T - 1.0) / 2.0, -1.0, 1.0))
    return int(np.argmin(ang.sum(axis=1)))


def _tangents(R: np.ndarray, Rs: np.ndarray) -> np.ndarray:
    return np.array([so3_log(R.T @ Ri) for Ri in Rs])


def geodesic_median(rotations, R0: np.ndarray | None = None, iters: int = 100, tol: float = 1e-8) -> np.ndarray:
    """The L1 (geodesic) median by Weiszfeld iterations on SO(3)."""
    Rs = _as_stack(rotations)
    R = Rs[medoid(Rs)].copy() if R0 is None else np.asarray(R0, dtype=float).copy()
    for _ in range(iters):
        v = _tangents(R, Rs)
        d = np.linalg.norm(v, axis=1)
        w = 1.0 / np.maximum(d, 1e-9)
        step = (w[:, None] * v).sum(axis=0) / w.sum()
        R = project_to_so3(R @ so3_exp(step))
        if np.linalg.norm(step) < tol:
            break
    return R


def karcher_mean(rotations, R0: np.ndarray | None = None, iters: int = 50, tol: float = 1e-12) -> np.ndarray:
    """The geodesic L2 (Karcher) mean by gradient steps on SO(3)."""
    Rs = _as_stack(rotations)
    R = project_to_so3(Rs.sum(axis=0)) if R0 is None else np.asarray(R0, dtype=float).copy()
    for _ in range(iters):
        step = _tangents(R, Rs).mean(axis=0)
        R = project_to_so3(R @ so3_exp(step))
        if np.linalg.norm(step) < tol:
            break
    return R


def robust_rotation_average(rotations, floor_deg: float = 3.0, k: float = 2.5) -> RotationAverage:
    """Median, outlier cut, mean of the inliers (see the module docstring)."""
    Rs = _as_stack(rotations)
    R_med = geodesic_median(Rs)
    res_med = np.degrees(angles_to(R_med, Rs))
    threshold = max(float(floor_deg), k * float(np.median(res_med)))
    inliers = res_med <= threshold
    R = karcher_mean(Rs[inliers], R0=R_med)
    res = np.degrees(angles_to(R, Rs))
    return RotationAverage(R=R, inliers=inliers, residuals_deg=res,
                           residual_deg=float(np.sqrt(np.mean(res[inliers] ** 2))), threshold_deg=threshold)
