"""Physical plausibility: interpenetration of two persons' capsule bodies, floor penetration and foot skating.

World frame: metres, Z up, floor at ``floor_z_m``. Results are in millimetres. Missing (NaN) inputs are skipped; a
frame with nothing to measure comes back NaN.
"""

from __future__ import annotations

import numpy as np

M_TO_MM = 1000.0
_EPS = 1e-12
_PAIRS_PER_CHUNK = 1 << 16  # bounds the (t, Ga, Gb, 3) temporaries (about 20 temporaries of 1.5 MB) on any bout


def segment_distance(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Shortest distance between segments [p0, p1] and [q0, q1], ``(..., 3) x 4 -> (...)``, broadcasting.

    Closed form of Ericson, *Real-Time Collision Detection* (2005), sec. 5.1.9: minimise over the segment
    parameters s, t in [0, 1] with clamping; handles parallel and point-like (zero-length) segments.
    """
    d1 = np.asarray(p1, dtype=np.float64) - p0
    d2 = np.asarray(q1, dtype=np.float64) - q0
    r = np.asarray(p0, dtype=np.float64) - q0
    a = np.einsum("...i,...i->...", d1, d1)
    e = np.einsum("...i,...i->...", d2, d2)
    f = np.einsum("...i,...i->...", d2, r)
    c = np.einsum("...i,...i->...", d1, r)
    b = np.einsum("...i,...i->...", d1, d2)
    a_ok, e_ok = a > _EPS, e > _EPS
    safe_a, safe_e = np.where(a_ok, a, 1.0), np.where(e_ok, e, 1.0)
    denom = a * e - b * b
    # General case: s on the infinite lines (0 when parallel), then t from s, then s again from the clamped t.
    parallel = denom <= _EPS * np.maximum(a * e, _EPS)
    s = np.where(parallel, 0.0, np.clip((b * f - c * e) / np.where(parallel, 1.0, denom), 0.0, 1.0))
    t = (b * s + f) / safe_e
    s = np.where(t < 0.0, np.clip(-c / safe_a, 0.0, 1.0), np.where(t > 1.0, np.clip((b - c) / safe_a, 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    # Point-like segments (the general path already gives t = clamp(f / e) for a point p, and t = 0 for a point q).
    s = np.where(~a_ok, 0.0, np.where(~e_ok, np.clip(-c / safe_a, 0.0, 1.0), s))
    closest = r + d1 * s[..., None] - d2 * t[..., None]
    return np.linalg.norm(closest, axis=-1)


def interpenetration_depth_mm(capsules_a_m: np.ndarray, radii_a_m: np.ndarray,
                              capsules_b_m: np.ndarray, radii_b_m: np.ndarray) -> np.ndarray:
    """Deepest capsule overlap between person A and person B per frame, ``-> (T,) mm``.

    ``capsules_*_m`` are segment endpoints ``(T, G, 2, 3)`` m (a sphere has equal endpoints), ``radii_*_m``
    ``(G,)`` m. Depth per frame = ``max over (i in A, j in B) of max(0, r_i + r_j - dist(seg_i, seg_j))``: 0 when the
    bodies do not touch. Pairs with a missing endpoint are skipped; NaN when a frame has no complete pair.
    """
    ca = np.asarray(capsules_a_m, dtype=np.float64)
    cb = np.asarray(capsules_b_m, dtype=np.float64)
    ra = np.asarray(radii_a_m, dtype=np.float64).reshape(-1)
    rb = np.asarray(radii_b_m, dtype=np.float64).reshape(-1)
    if ca.ndim != 4 or ca.shape[2:] != (2, 3) or cb.ndim != 4 or cb.shape[2:] != (2, 3) or ca.shape[0] != cb.shape[0]:
        raise ValueError(f"capsules must be (T, G, 2, 3) with equal T, got {ca.shape} and {cb.shape}")
    if ra.shape != (ca.shape[1],) or rb.shape != (cb.shape[1],):
        raise ValueError(f"radii {ra.shape}, {rb.shape} do not match capsule counts {ca.shape[1]}, {cb.shape[1]}")
    n_frames = ca.shape[0]
    depth = np.full(n_frames, np.nan)
    chunk = max(1, _PAIRS_PER_CHUNK // max(1, ca.shape[1] * cb.shape[1]))
    reach = ra[:, None] + rb[None, :]
    for start in range(0, n_frames, chunk):
        a = ca[start:start + chunk, :, None]  # (t, Ga, 1, 2, 3)
        b = cb[start:start + chunk, None, :]  # (t, 1, Gb, 2, 3)
        dist = segment_distance(a[..., 0, :], a[..., 1, :], b[..., 0, :], b[..., 1, :])  # (t, Ga, Gb)
        overlap = np.maximum(reach - dist, 0.0)
        valid = np.isfinite(overlap)
        best = np.where(valid, overlap, -np.inf).max(axis=(1, 2), initial=-np.inf)
        depth[start:start + chunk] = np.where(valid.any(axis=(1, 2)), best, np.nan)
    return depth * M_TO_MM


def floor_penetration_mm(lowest_points_z: np.ndarray, floor_z_m: float = 0.0) -> np.ndarray:
    """Depth below the floor per frame, ``(T,) or (T, K) m -> (T,) mm``: ``max(0, floor_z_m - min_k z)``.

    ``lowest_points_z`` holds the height of the lowest body point(s) each frame (e.g. per person or per foot);
    NaN entries are ignored, and a frame with none left is NaN.
    """
    z = np.asarray(lowest_points_z, dtype=np.float64)
    z = z.reshape(z.shape[0], -1)
    finite = np.isfinite(z)
    lowest = np.where(finite, z, np.inf).min(axis=1, initial=np.inf)
    return np.where(finite.any(axis=1), np.maximum(floor_z_m - lowest, 0.0), np.nan) * M_TO_MM


def _contact_displacements_m(foot_positions: np.ndarray, contact_height_m: float,
                             floor_z_m: float) -> tuple[np.ndarray, np.ndarray]:
    """``(T, F, 3) m -> (T-1, F) m`` horizontal steps and the mask of steps in contact at both ends."""
    x = np.asarray(foot_positions, dtype=np.float64)
    if x.ndim != 3 or x.shape[-1] != 3:
        raise ValueError(f"foot_positions must be (T, F, 3), got {x.shape}")
    low = (x[..., 2] - floor_z_m) < contact_height_m  # NaN heights compare False: not in contact
    step = np.linalg.norm(x[1:, :, :2] - x[:-1, :, :2], axis=-1)
    in_contact = low[1:] & low[:-1] & np.isfinite(step)
    return step, in_contact


def foot_skating_mm(foot_positions: np.ndarray, contact_height_m: float = 0.05, floor_z_m: float = 0.0) -> float:
    """Mean horizontal displacement of feet in contact, per frame step, ``(T, F, 3) m -> mm`` (per frame).

    A foot joint is in contact at a frame when its height above the floor is below ``contact_height_m``; a step
    t -> t+1 counts when the foot is in contact in both frames, and contributes ``||xy[t+1] - xy[t]||``. The value
    is the mean over all counted (step, foot) pairs; NaN when there is none. This is the foot-sliding measure of
    SimPoE (Yuan et al., CVPR 2021) and Kinpoly (Luo et al., NeurIPS 2021) -- average displacement of ground-contact
    points between adjacent frames -- on foot joints with a height test. It scales with 1/fps; see
    :func:`foot_skating_mm_s` for a rate-independent speed.
    """
    step, in_contact = _contact_displacements_m(foot_positions, contact_height_m, floor_z_m)
    n = int(np.count_nonzero(in_contact))
    return float(step[in_contact].sum() / n * M_TO_MM) if n else float("nan")


def foot_skating_mm_s(foot_positions: np.ndarray, fps: float, contact_height_m: float = 0.05,
                      floor_z_m: float = 0.0) -> float:
    """:func:`foot_skating_mm` times ``fps``: the mean sliding speed of feet in contact, ``(T, F, 3) m -> mm/s``."""
    if fps <= 0:
        raise ValueError(f"fps must be positive, got {fps}")
    return foot_skating_mm(foot_positions, contact_height_m, floor_z_m) * fps
