"""Confidence-weighted linear triangulation (the poster's Eq. 1) and reprojection-based view rejection.

Eq. 1 stacks, for every camera j that sees the point, the two rows ``μ_j (P1_j − u_j P3_j)`` and
``μ_j (P2_j − v_j P3_j)`` into A (2C, 4) and takes the right singular vector of A with the smallest singular value.
That vector is the eigenvector of the symmetric 4×4 normal matrix M = AᵀA with the smallest eigenvalue, which is
what :func:`triangulate_weighted` computes, for a whole batch at once:

1. M is assembled with one matrix product: every entry of M is linear in (μ², μ²u, μ²v, μ²(u²+v²)) per camera.
2. The smallest eigenvalue λ is the smallest root of det(M − λI), a quartic whose coefficients are sums of
   principal minors of M. Newton's method from λ = 0 (left of every root; all roots real) rises monotonically to
   it, quadratically once close: a few steps on (N,) arrays.
3. With M = [[B, b], [bᵀ, c]] the eigenvector is (X, 1) with X = −(B − λI)⁻¹ b, one closed-form 3×3 solve.
   A point is accepted when B − λI is positive definite (then λ is provably M's smallest eigenvalue, by
   interlacing) and Newton converged; the rare rest (near-degenerate geometry) goes to ``np.linalg.eigh``.
Work runs in chunks of a few thousand points so the temporaries stay in cache.

Conditioning: each P is scaled so that ‖P3[:3]‖ = 1 (the canonical ``K [R | t]`` form, so rows are in pixel units
and Eq. 1's weights are exactly μ_j), then all by one common factor. Frame: the homogeneous solution minimises
‖A X‖ over ‖X‖ = 1, and ‖(x, 1)‖ depends on where the origin is (a rotation about it keeps it, a translation does
not): solved in the calibration's own world, the same 2D gave points up to 94 mm apart in two world frames of one
rig (noisy 2D at 160x120 px). Eq. 1 is therefore solved with the origin at the rig's centre (the mean of the
camera centres, which moves with the world) and translated back: the literal Eq. 1 solution in that frame, the same
points whatever world frame the calibration uses. Pixel coordinates must be undistorted (ideal pinhole).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MIN_VIEWS = 2
_NEWTON_STEPS = 12
_CHUNK = 8192
_STEP_TOLERANCE = 1e-10
# Upper-triangle entries of a symmetric 4×4 matrix, in the order M is assembled.
_IU = np.triu_indices(4)


def canonical_projections(P: np.ndarray) -> np.ndarray:
    """(C, 3, 4) projection matrices -> (C, 3, 4) scaled so ‖P3[:3]‖ = 1 (pixel rows), sign making depth positive
    for points in front of the camera (det of the left 3×3 positive)."""
    P = np.asarray(P, dtype=np.float64)
    scale = np.linalg.norm(P[:, 2, :3], axis=-1)
    sign = np.sign(np.linalg.det(P[:, :, :3]))
    sign[sign == 0] = 1.0
    return P / (scale * sign)[:, None, None]


def _valid_weights(xy: np.ndarray, weight: np.ndarray) -> np.ndarray:
    w = np.where(np.isfinite(xy).all(axis=-1) & np.isfinite(weight) & (weight > 0), weight, 0.0)
    return w


def design_matrix(P: np.ndarray, xy: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """The literal Eq. 1 system: P (C, 3, 4), xy (..., C, 2) px, weight (..., C) -> A (..., 2C, 4).

    Uses the canonical P (:func:`canonical_projections`); invalid or zero-weight views give zero rows.
    """
    Pc = canonical_projections(P)
    w = _valid_weights(xy, weight)
    uv = np.nan_to_num(np.asarray(xy, dtype=np.float64))
    rows = Pc[:, :2, :] - uv[..., :, :, None] * Pc[:, 2:3, :]  # (..., C, 2, 4)
    rows = rows * w[..., :, None, None]
    return rows.reshape(rows.shape[:-3] + (-1, 4))


def _camera_basis(Pc: np.ndarray) -> np.ndarray:
    """(C, 3, 4) -> (C, 4, 10): M's upper triangle per unit of (μ², μ²u, μ²v, μ²(u²+v²))."""
    p1, p2, p3 = Pc[:, 0], Pc[:, 1], Pc[:, 2]
    outer = lambda a, b: a[:, :, None] * b[:, None, :]  # noqa: E731
    g0 = outer(p1, p1) + outer(p2, p2)
    g1 = -(outer(p1, p3) + outer(p3, p1))
    g2 = -(outer(p2, p3) + outer(p3, p2))
    g3 = outer(p3, p3)
    return np.stack([g[:, _IU[0], _IU[1]] for g in (g0, g1, g2, g3)], axis=1)


def rig_centre(P: np.ndarray) -> np.ndarray:
    """(C, 3, 4) projection matrices -> (3,) the mean of the camera centres (world m), the origin Eq. 1 is solved
    about (see the module docstring)."""
    P = np.asarray(P, dtype=np.float64)
    return -np.linalg.solve(P[:, :, :3], P[:, :, 3:])[..., 0].mean(axis=0)


def centred_projections(P: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """(C, 3, 4), (3,) m -> (C, 3, 4) the same cameras in a world whose origin is at ``centre``
    (P [x + centre; 1] = P' [x; 1])."""
    P = np.asarray(P, dtype=np.float64)
    out = P.copy()
    out[:, :, 3] = P[:, :, 3] + P[:, :, :3] @ centre
    return out


def _scaled_basis(P: np.ndarray) -> np.ndarray:
    Pc = canonical_projections(P)
    scale = 1.0 / np.median(np.linalg.norm(Pc[:, 0, :3], axis=-1))  # one common factor: keeps M near unit size
    return _camera_basis(Pc * scale).reshape(-1, 10)  # (4C, 10)


def _normal_upper_t(basis: np.ndarray, xy: np.ndarray, weight: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(4C, 10), (n, C, 2) px, (n, C) -> (M's upper triangle transposed (10, n), valid views (n,) count)."""
    u, v = xy[..., 0], xy[..., 1]
    valid = np.isfinite(u + v) & (weight > 0)  # NaN weight compares False
    w2 = np.where(valid, weight * weight, 0.0)
    u = np.where(valid, u, 0.0)
    v = np.where(valid, v, 0.0)
    feats = np.empty(w2.shape + (4,))
    feats[..., 0] = w2
    np.multiply(w2, u, out=feats[..., 1])
    np.multiply(w2, v, out=feats[..., 2])
    feats[..., 3] = feats[..., 1] * u + feats[..., 2] * v
    mt = basis.T @ feats.reshape(len(w2), -1).T
    return mt, valid.sum(axis=1)


def normal_matrices(P: np.ndarray, xy: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """M = AᵀA of Eq. 1 up to one common scale, without forming A: (C, 3, 4), (N, C, 2) px, (N, C) -> (N, 10)
    upper triangle, row-major (m00, m01, m02, m03, m11, m12, m13, m22, m23, m33)."""
    mt, _ = _normal_upper_t(_scaled_basis(P), np.asarray(xy, np.float64), np.asarray(weight, np.float64))
    return mt.T


def _solve_smallest(m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, 10) upper triangles of PSD 4×4 M -> (X (N, 3), ok (N,) bool): X of M's smallest eigenvector (X, 1)."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return _newton_smallest(np.ascontiguousarray(m.T))


def _newton_smallest(mt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    m00, m01, m02, m03, m11, m12, m13, m22, m23, m33 = mt
    # Characteristic polynomial det(M − λI) = λ⁴ − e1 λ³ + e2 λ² − e3 λ + e4 (sums of principal minors).
    p01, p02, p03 = m00 * m11 - m01 * m01, m00 * m22 - m02 * m02, m00 * m33 - m03 * m03
    p12, p13, p23 = m11 * m22 - m12 * m12, m11 * m33 - m13 * m13, m22 * m33 - m23 * m23
    e1 = m00 + m11 + m22 + m33
    e2 = p01 + p02 + p03 + p12 + p13 + p23
    e3 = (_sym_det3(m00, m11, m22, m01, m02, m12) + _sym_det3(m00, m11, m33, m01, m03, m13)
          + _sym_det3(m00, m22, m33, m02, m03, m23) + _sym_det3(m11, m22, m33, m12, m13, m23))
    s1, s2 = m00 * m12 - m01 * m02, m00 * m13 - m01 * m03
    s3, s4, s5 = m01 * m12 - m11 * m02, m01 * m13 - m11 * m03, m02 * m13 - m12 * m03
    c4, c3 = m12 * m33 - m13 * m23, m12 * m23 - m13 * m22
    c2, c1, c0 = m02 * m33 - m03 * m23, m02 * m23 - m03 * m22, m02 * m13 - m03 * m12
    e4 = p01 * p23 - s1 * c4 + s2 * c3 + s3 * c2 - s4 * c1 + s5 * c0
    # Newton from λ = 0, left of the smallest root: for a polynomial with only real roots the iterates rise
    # monotonically to that root, and converge quadratically once λ/λ₂ is small (a few steps).
    lam = np.zeros_like(e1)
    step = lam
    for _ in range(_NEWTON_STEPS):
        g = (((lam - e1) * lam + e2) * lam - e3) * lam + e4
        dg = ((4.0 * lam - 3.0 * e1) * lam + 2.0 * e2) * lam - e3
        step = g / dg
        lam = lam - step
        if np.all(np.abs(step) <= _STEP_TOLERANCE * (np.abs(lam) + 1e-6 * e1)):
            break
    converged = np.abs(step) <= _STEP_TOLERANCE * (np.abs(lam) + 1e-6 * e1)
    # X = −(B − λI)⁻¹ b by the adjugate of the symmetric 3×3 block.
    a00, a11, a22 = m00 - lam, m11 - lam, m22 - lam
    k00 = a11 * a22 - m12 * m12
    k01 = m02 * m12 - m01 * a22
    k02 = m01 * m12 - m02 * a11
    k11 = a00 * a22 - m02 * m02
    k12 = m01 * m02 - a00 * m12
    k22 = a00 * a11 - m01 * m01
    det = a00 * k00 + m01 * k01 + m02 * k02
    inv_det = -1.0 / det
    x = (k00 * m03 + k01 * m13 + k02 * m23) * inv_det
    y = (k01 * m03 + k11 * m13 + k12 * m23) * inv_det
    z = (k02 * m03 + k12 * m13 + k22 * m23) * inv_det
    # B − λI positive definite (leading minors) proves λ is M's smallest eigenvalue (interlacing).
    ok = (a00 > 0) & (k22 > 0) & (det > 0) & converged & np.isfinite(x + y + z)
    return np.stack([x, y, z], axis=-1), ok


def _sym_det3(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, e: np.ndarray,
              f: np.ndarray) -> np.ndarray:
    """det [[a, d, e], [d, b, f], [e, f, c]], elementwise."""
    return a * (b * c - f * f) - d * (d * c - e * f) + e * (d * f - b * e)


def _solve_eigh(m: np.ndarray) -> np.ndarray:
    full = np.zeros((m.shape[0], 4, 4))
    full[:, _IU[0], _IU[1]] = m
    full[:, _IU[1], _IU[0]] = m
    vec = np.linalg.eigh(full)[1][:, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        return vec[:, :3] / vec[:, 3:4]


def triangulate_weighted(P: np.ndarray, xy: np.ndarray, weight: np.ndarray | None = None) -> np.ndarray:
    """Eq. 1 for a batch: P (C, 3, 4), xy (..., C, 2) undistorted px, weight μ (..., C) -> points (..., 3) m.

    Solved about the rig's centre (:func:`rig_centre`), so the points move with the calibration's world frame.

    NaN pixels and zero/NaN weights drop their view; points with fewer than two valid views are NaN.
    ``weight=None`` weighs all views equally (plain DLT).
    """
    xy = np.asarray(xy, dtype=np.float64)
    P = np.asarray(P, dtype=np.float64)
    lead, n_cams = xy.shape[:-2], xy.shape[-2]
    if xy.shape[-1] != 2 or P.shape != (n_cams, 3, 4):
        raise ValueError(f"need P (C, 3, 4) and xy (..., C, 2); got P {P.shape}, xy {xy.shape}")
    xy2 = xy.reshape(-1, n_cams, 2)
    if weight is None:
        w2 = np.ones(xy2.shape[:-1])
    else:
        w2 = np.broadcast_to(np.asarray(weight, dtype=np.float64), lead + (n_cams,)).reshape(-1, n_cams)
    centre = rig_centre(P)
    basis = _scaled_basis(centred_projections(P, centre))
    out = np.empty((len(xy2), 3))
    for start in range(0, len(xy2), _CHUNK):  # chunks keep the ~100 temporaries in cache
        sl = slice(start, start + _CHUNK)
        mt, n_valid = _normal_upper_t(basis, xy2[sl], w2[sl])
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            points, ok = _newton_smallest(mt)
        todo = ~ok & (n_valid >= MIN_VIEWS)
        if todo.any():
            points[todo] = _solve_eigh(mt[:, todo].T)
        points[n_valid < MIN_VIEWS] = np.nan
        out[sl] = points + centre
    return out.reshape(lead + (3,))


def reproject(P: np.ndarray, points: np.ndarray) -> np.ndarray:
    """P (C, 3, 4), points (..., 3) m -> (..., C, 2) undistorted px; points behind a camera give NaN."""
    Pc = canonical_projections(P)
    h = np.einsum("cij,...j->...ci", Pc[:, :, :3], points) + Pc[:, :, 3]
    depth = h[..., 2:3]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(depth > 0, h[..., :2] / depth, np.nan)


def reprojection_errors(P: np.ndarray, points: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """(C, 3, 4), points (..., 3) m, xy (..., C, 2) px -> per-view distance (..., C) px (NaN where unobserved)."""
    return np.linalg.norm(reproject(P, points) - xy, axis=-1)


@dataclass(frozen=True)
class RobustResult:
    """Output of :func:`triangulate_robust`; ``...`` are the leading dims of the input."""

    points: np.ndarray  # (..., 3) m, NaN where < 2 views remain
    reproj_error_px: np.ndarray  # (...,) mean reprojection error over the views used, px
    views_used: np.ndarray  # (..., C) bool


def triangulate_robust(P: np.ndarray, xy: np.ndarray, weight: np.ndarray | None = None, *,
                       threshold_px: float = 15.0, max_rejections: int | None = None) -> RobustResult:
    """Eq. 1 with view rejection: P (C, 3, 4), xy (..., C, 2) undistorted px, weight (..., C) -> RobustResult.

    Each round reprojects every point; where some used view's error exceeds ``threshold_px`` and at least three
    views are in use, it drops the view whose removal leaves the smallest worst error (leave-one-out re-solves,
    batched) and re-solves only the points that changed.
    ``max_rejections`` rounds at most (default C − 2, enough to get down to two views).
    """
    xy = np.asarray(xy, dtype=np.float64)
    lead, n_cams = xy.shape[:-2], xy.shape[-2]
    xy2 = xy.reshape(-1, n_cams, 2)
    w = np.ones(xy2.shape[:-1]) if weight is None else np.broadcast_to(weight, xy.shape[:-1]).reshape(-1, n_cams)
    w = _valid_weights(xy2, np.asarray(w, dtype=np.float64))
    used = w > 0
    points = triangulate_weighted(P, xy2, w)
    rounds = n_cams - MIN_VIEWS if max_rejections is None else max_rejections
    err = reprojection_errors(P, points, xy2)
    for _ in range(max(rounds, 0)):
        worst_err = np.where(used, np.nan_to_num(err, nan=np.inf), -np.inf).max(axis=1)
        idx = np.flatnonzero((worst_err > threshold_px) & (used.sum(axis=1) > MIN_VIEWS))
        if idx.size == 0:
            break
        drop = _best_view_to_drop(P, xy2[idx], w[idx], used[idx])
        used[idx, drop] = False
        points[idx] = triangulate_weighted(P, xy2[idx], np.where(used[idx], w[idx], 0.0))
        err[idx] = reprojection_errors(P, points[idx], xy2[idx])
    with np.errstate(invalid="ignore"):
        mean_err = np.where(used, err, 0.0).sum(axis=1) / used.sum(axis=1)
    failed = ~np.isfinite(points).all(axis=1)
    mean_err[failed] = np.nan
    used[failed] = False
    return RobustResult(points.reshape(lead + (3,)), mean_err.reshape(lead), used.reshape(lead + (n_cams,)))


def _best_view_to_drop(P: np.ndarray, xy: np.ndarray, w: np.ndarray, used: np.ndarray) -> np.ndarray:
    """(n, C, 2), (n, C), (n, C) bool -> (n,) the view whose removal leaves the smallest worst reprojection error
    among the remaining views (leave-one-out: more reliable than dropping the worst view, which a bad view can
    hide by dragging the point toward itself)."""
    n, c = used.shape
    trial = np.repeat(used[:, None, :], c, axis=1) & ~np.eye(c, dtype=bool)  # (n, C drop, C)
    pts = triangulate_weighted(P, np.repeat(xy[:, None], c, axis=1), np.where(trial, w[:, None], 0.0))
    err = reprojection_errors(P, pts, np.repeat(xy[:, None], c, axis=1))
    score = np.where(trial, np.nan_to_num(err, nan=np.inf), -np.inf).max(axis=2)
    score[~used] = np.inf
    return score.argmin(axis=1)


def view_weights(confidence: np.ndarray, per_joint: bool = False, joint_axis: int = -2) -> np.ndarray:
    """Eq. 1's μ from keypoint confidences (..., J, C) -> weights (..., J, C).

    Default: μ_j = mean confidence over the person's joints in camera j (NaN-aware), shared by all joints;
    ``per_joint=True`` uses each keypoint's own confidence instead.
    """
    conf = np.asarray(confidence, dtype=np.float64)
    if per_joint:
        return np.nan_to_num(conf)
    finite = np.isfinite(conf)
    total = np.where(finite, conf, 0.0).sum(axis=joint_axis, keepdims=True)
    count = finite.sum(axis=joint_axis, keepdims=True)
    mean = np.divide(total, count, out=np.zeros_like(total), where=count > 0)
    return np.broadcast_to(mean, conf.shape).copy()
