"""Triangulation stage: Eq. 1 kernel, view rejection, trajectory clean-up, EKF fallback, 2D noise model, door."""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ringcap.associate.result import Association
from ringcap.cameras import Camera, Rig
from ringcap.io.keypoints2d import Keypoints2D
from ringcap.joints import COCO17_BONES
from ringcap.triangulate import dlt
from ringcap.triangulate.dlt import (centred_projections, design_matrix, rig_centre, triangulate_robust,
                                    triangulate_weighted, view_weights)
from ringcap.triangulate.ekf import EKFSettings, ekf_track
from ringcap.triangulate.noise import NoiseSettings, simulate_detections
from ringcap.triangulate.outliers import TrajectorySettings, bone_outliers, clean_trajectories, fill_gaps
from ringcap.triangulate.stage import Source, TriangulationSettings, triangulate_bout

FPS = 30.0


def _look_at(name: str, eye: np.ndarray, f_px: float, dist: tuple[float, ...]) -> Camera:
    z = np.array([0.0, 0.0, 1.0]) - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    R = np.stack([x, np.cross(z, x), z])
    K = np.array([[f_px, 0, 959.5], [0, f_px, 539.5], [0, 0, 1]])
    return Camera(name, K, np.array(dist), R, -R @ eye, (1920, 1080))


def ring_rig(n: int = 5, dist: tuple[float, ...] = (0, 0, 0, 0, 0)) -> Rig:
    a = 2 * np.pi * np.arange(n) / n
    return Rig(tuple(_look_at(f"cam{i}", np.array([6 * np.cos(a[i]), 6 * np.sin(a[i]), 2.5]), 1000 + 80 * i, dist)
                     for i in range(n)))


def _views(rig: Rig, points: np.ndarray) -> np.ndarray:
    """(..., 3) -> (..., C, 2) undistorted px."""
    return np.moveaxis(rig.project(points, distort=False), 0, -2)


@pytest.fixture(scope="module")
def rig() -> Rig:
    return ring_rig()


# --- Eq. 1 kernel ------------------------------------------------------------------------------------------------

def test_noiseless_points_recovered_from_every_camera_subset(rig: Rig) -> None:
    rng = np.random.default_rng(0)
    truth = rng.uniform([-2, -2, 0], [2, 2, 2], (200, 3))
    xy = _views(rig, truth)
    P = rig.projection_matrices()
    for k in range(2, 6):
        for subset in combinations(range(5), k):
            masked = np.full_like(xy, np.nan)
            masked[:, subset] = xy[:, subset]
            est = triangulate_weighted(P, masked, rng.uniform(0.2, 1.0, (200, 5)))
            assert np.abs(est - truth).max() < 1e-9, subset


def test_fewer_than_two_views_give_nan(rig: Rig) -> None:
    xy = _views(rig, np.array([[0.0, 0.0, 1.0]] * 3))
    w = np.ones((3, 5))
    w[0, 1:] = 0.0  # one view by weight
    xy[1, 1:] = np.nan  # one view by NaN
    w[2] = 0.0
    assert np.isnan(triangulate_weighted(rig.projection_matrices(), xy, w)).all()


def test_agrees_with_literal_svd_of_eq1(rig: Rig) -> None:
    rng = np.random.default_rng(1)
    n = 5000
    truth = rng.uniform([-2.5, -2.5, 0], [2.5, 2.5, 2], (n, 3))
    xy = _views(rig, truth) + rng.normal(0, 8.0, (n, 5, 2))
    w = rng.uniform(0.1, 1.0, (n, 5)) * (rng.random((n, 5)) > 0.3)
    ok = (w > 0).sum(axis=1) >= 2
    # Eq. 1 about the rig's centre (the kernel's frame: the module docstring says why)
    centre = rig_centre(rig.projection_matrices())
    vh = np.linalg.svd(design_matrix(centred_projections(rig.projection_matrices(), centre), xy, w))[2][:, -1]
    ref = vh[:, :3] / vh[:, 3:] + centre
    est = triangulate_weighted(rig.projection_matrices(), xy, w)
    rel = np.linalg.norm(est[ok] - ref[ok], axis=1) / np.linalg.norm(ref[ok], axis=1)
    assert rel.max() < 1e-9
    assert np.isnan(est[~ok]).all()
    np.testing.assert_allclose(centre, np.mean([cam.center for cam in rig], axis=0), atol=1e-12)


def test_points_move_with_the_world_frame(rig: Rig) -> None:
    """The same noisy 2D in a rig moved to another world frame (rotated, shifted by metres): the same points,
    moved; Eq. 1 solved in the calibration's own world (the literal SVD) is not, by up to centimetres."""
    rng = np.random.default_rng(12)
    truth = rng.uniform([-2, -2, 0], [2, 2, 2], (3000, 3))
    xy = _views(rig, truth) + rng.normal(0, 6.0, (3000, 5, 2))
    w = rng.uniform(0.2, 1.0, (3000, 5))
    rot = Rotation.from_euler("zx", [40, 10], degrees=True).as_matrix()
    shift = np.array([0.7, -2.1, -1.3])
    moved = Rig(tuple(Camera(c.name, c.K, c.dist, c.R @ rot.T, c.t - c.R @ rot.T @ shift, c.image_size)
                      for c in rig))
    est = triangulate_weighted(rig.projection_matrices(), xy, w)
    est_moved = triangulate_weighted(moved.projection_matrices(), xy, w)
    assert np.abs((est_moved - shift) @ rot - est).max() < 1e-9
    literal = {}
    for name, r in (("original", rig), ("moved", moved)):
        vh = np.linalg.svd(design_matrix(r.projection_matrices(), xy, w))[2][:, -1]
        literal[name] = vh[:, :3] / vh[:, 3:]
    assert np.abs((literal["moved"] - shift) @ rot - literal["original"]).max() > 1e-3


def test_eigh_fallback_matches_newton(rig: Rig, monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(2)
    xy = _views(rig, rng.uniform(-1, 1, (300, 3)) + [0, 0, 1]) + rng.normal(0, 3, (300, 5, 2))
    fast = triangulate_weighted(rig.projection_matrices(), xy)
    calls: list[int] = []
    eigh = dlt._solve_eigh
    monkeypatch.setattr(dlt, "_solve_eigh", lambda m: calls.append(len(m)) or eigh(m))
    monkeypatch.setattr(dlt, "_NEWTON_STEPS", 1)  # too few steps: points fail the convergence test -> eigh
    slow = triangulate_weighted(rig.projection_matrices(), xy)
    assert sum(calls) > 250
    assert np.abs(fast - slow).max() < 1e-9


def test_lower_weight_on_noisy_view_reduces_error(rig: Rig) -> None:
    rng = np.random.default_rng(3)
    truth = rng.uniform([-2, -2, 0], [2, 2, 2], (2000, 3))
    xy = _views(rig, truth) + rng.normal(0, 0.5, (2000, 5, 2))
    xy[:, 2] += rng.normal(0, 25.0, (2000, 2))  # camera 2 is bad
    P = rig.projection_matrices()
    equal = np.linalg.norm(triangulate_weighted(P, xy, np.ones((2000, 5))) - truth, axis=1)
    w = np.ones((2000, 5))
    w[:, 2] = 0.1
    weighted = np.linalg.norm(triangulate_weighted(P, xy, w) - truth, axis=1)
    assert np.median(weighted) < 0.3 * np.median(equal)


def test_view_weights_person_mean_and_per_joint() -> None:
    conf = np.array([[0.2, 1.0], [0.4, np.nan], [0.9, 0.5]])  # (J=3, C=2)
    mean = view_weights(conf)
    assert np.allclose(mean[:, 0], 0.5) and np.allclose(mean[:, 1], 0.75)
    assert np.allclose(view_weights(conf, per_joint=True), np.nan_to_num(conf))


def test_outlier_view_is_rejected(rig: Rig) -> None:
    rng = np.random.default_rng(4)
    truth = rng.uniform([-2, -2, 0], [2, 2, 2], (500, 3))
    xy = _views(rig, truth) + rng.normal(0, 1.0, (500, 5, 2))
    bad = rng.integers(0, 5, 500)
    xy[np.arange(500), bad] += 150.0
    res = triangulate_robust(rig.projection_matrices(), xy, threshold_px=10.0)
    assert not res.views_used[np.arange(500), bad].any()
    assert res.views_used.sum(axis=1).min() == 4
    assert np.median(np.linalg.norm(res.points - truth, axis=1)) < 0.01
    assert np.nanmax(res.reproj_error_px) < 10.0


# --- trajectories ------------------------------------------------------------------------------------------------

def _smooth_path(n_t: int, phase: float = 0.0) -> np.ndarray:
    t = np.arange(n_t) / FPS
    w = 2 * np.pi * 0.5
    return np.stack([0.3 * np.cos(w * t + phase), 0.3 * np.sin(w * t + phase), 1.2 + 0.1 * np.sin(2 * w * t)], -1)


def test_spline_fills_gap_on_smooth_trajectory() -> None:
    truth = _smooth_path(90)[:, None]  # (T, 1, 3)
    holed = truth.copy()
    holed[40:48] = np.nan
    holed[60:80] = np.nan  # longer than max gap: left alone
    filled, mask = fill_gaps(holed, max_gap_frames=10)
    assert mask[40:48].all() and not mask[60:80].any() and not mask[:40].any()
    # Cubic interpolation error ≤ h⁴·max|x''''|/384 with h = 0.3 s and the 1 Hz, 0.1 m bob: ≈ 3 mm.
    assert np.abs(filled[40:48] - truth[40:48]).max() < 3e-3
    assert np.isnan(filled[60:80]).all()


def _skeleton(n_t: int) -> np.ndarray:
    """(T, 1, 17, 3) a rigid COCO17-like body translating smoothly."""
    rng = np.random.default_rng(5)
    body = rng.uniform(-0.4, 0.4, (17, 3)) + [0, 0, 1.0]
    return body[None, None] + _smooth_path(n_t)[:, None, None]


def test_clean_trajectories_removes_spike_and_bone_outlier() -> None:
    truth = _skeleton(60)
    pts = truth.copy()
    pts[20, 0, 9] += [0.8, 0.0, 0.0]  # wrist spike: 24 m/s in and out
    pts[35, 0, 7] += [0.2, 0.0, 0.0]  # elbow off (6 m/s, under the speed limit): both its bones deviate > 10 %
    err = np.full(pts.shape[:-1], 2.0)
    err[50, 0, 3] = 80.0  # bad reprojection
    res = clean_trajectories(pts, err, FPS, TrajectorySettings(max_bone_deviation=0.1, smoothing_cutoff_hz=None))
    assert res.outlier[20, 0, 9] and res.outlier[35, 0, 7] and res.outlier[50, 0, 3]
    assert res.outlier.sum() <= 5  # few collateral flags
    assert res.filled[20, 0, 9] and res.filled[35, 0, 7]
    for t, j in ((20, 9), (35, 7), (50, 3)):
        assert np.linalg.norm(res.points[t, 0, j] - truth[t, 0, j]) < 0.005


def test_bone_outliers_blame_the_shared_joint() -> None:
    pts = _skeleton(5)
    pts[2, 0, 7] += [0.3, 0.0, 0.0]  # left elbow: bones (5,7) and (7,9)
    flags = bone_outliers(pts, 0.1)
    assert flags[2, 0, 7]
    assert not flags[2, 0, 5] and not flags[2, 0, 9]
    assert flags.sum() == 1
    assert all(len(b) == 2 for b in COCO17_BONES)


def test_bone_test_ignores_noise_on_short_face_bones() -> None:
    """Two-view triangulation noise (σ ≈ 2.5 cm per axis) on a standing body: the face bones (3-7 cm) deviate by
    > 30 % all the time, which the absolute floor ``min_bone_deviation_m`` keeps from being flagged; a real
    outlier (an elbow 0.25 m off) still is."""
    rng = np.random.default_rng(11)
    body = np.array([
        [0.00, 0.08, 1.62], [0.04, 0.06, 1.66], [-0.04, 0.06, 1.66], [0.08, 0.00, 1.64], [-0.08, 0.00, 1.64],
        [0.20, 0.00, 1.42], [-0.20, 0.00, 1.42], [0.28, 0.10, 1.15], [-0.28, 0.10, 1.15], [0.22, 0.30, 1.25],
        [-0.22, 0.30, 1.25], [0.12, 0.00, 0.95], [-0.12, 0.00, 0.95], [0.13, 0.05, 0.50], [-0.13, 0.05, 0.50],
        [0.13, 0.00, 0.08], [-0.13, 0.00, 0.08]])
    pts = body[None, None] + _smooth_path(200)[:, None, None] + rng.normal(0, 0.025, (200, 1, 17, 3))
    pts[100, 0, 7] += [0.25, 0.0, 0.0]
    default = TrajectorySettings()
    flags = bone_outliers(pts, default.max_bone_deviation, default.min_bone_deviation_m)
    relative_only = bone_outliers(pts, default.max_bone_deviation)
    face = slice(0, 5)
    assert relative_only[:, :, face].mean() > 0.2  # the relative test alone flags the face all the time
    assert flags[:, :, face].mean() < 0.01
    assert flags[100, 0, 7] and flags.mean() < 0.005


def test_smoothing_reduces_jitter() -> None:
    rng = np.random.default_rng(6)
    truth = _skeleton(150)
    noisy = truth + rng.normal(0, 0.01, truth.shape)
    res = clean_trajectories(noisy, np.zeros(truth.shape[:-1]), FPS, TrajectorySettings(smoothing_cutoff_hz=4.0))
    assert np.sqrt(np.mean((res.points - truth) ** 2)) < 0.6 * np.sqrt(np.mean((noisy - truth) ** 2))


# --- EKF ---------------------------------------------------------------------------------------------------------

def test_ekf_tracks_through_one_second_single_view_gap(rig: Rig) -> None:
    """Bound: 0.15 m. Lateral error ≈ depth · σ/f ≈ 6 m · 1 px / 1000 px ≈ 6 mm; the depth along the one camera's
    ray is unobserved and bridged by the constant-acceleration smoother: the path (r 0.3 m circle at 0.5 Hz, half
    a turn in the gap) departs from a smooth bridge by at most ~0.1 m. Without the 2D view the error is larger."""
    rng = np.random.default_rng(7)
    n_t, gap = 120, slice(40, 70)
    truth = np.stack([_smooth_path(n_t, ph) for ph in np.linspace(0, 3, 4)], axis=1)  # (T, B=4, 3)
    xy = _views(rig, truth) + rng.normal(0, 1.0, (n_t, 4, 5, 2))
    conf = np.full(xy.shape[:-1], 0.9)
    pts = truth + rng.normal(0, 0.01, truth.shape)
    pts[gap] = np.nan
    single = xy.copy()
    single[gap, :, 1:] = np.nan
    res = ekf_track(rig.projection_matrices(), single, conf, pts, FPS, EKFSettings())
    err = np.linalg.norm(res.points - truth, axis=-1)
    assert err[gap].max() < 0.15
    assert (res.used_2d[gap] == 1).all() and res.confident[gap].all()
    blind = xy.copy()
    blind[gap] = np.nan
    res_blind = ekf_track(rig.projection_matrices(), blind, conf, pts, FPS, EKFSettings())
    assert err[gap].mean() < 0.6 * np.linalg.norm(res_blind.points - truth, axis=-1)[gap].mean()


# --- noise model -------------------------------------------------------------------------------------------------

def test_noise_statistics_match_settings() -> None:
    rng = np.random.default_rng(8)
    shape = (400, 4, 2, 17)
    gt = rng.uniform(100, 1800, shape + (2,))
    visible = rng.random(shape) > 0.2
    s = NoiseSettings(jitter_px=3.0, swap_prob=0.05, outlier_prob=0.02, outlier_px=80.0, occluded_drop_prob=0.5)
    det = simulate_detections(gt, visible, s, np.random.default_rng(9))
    plain = visible & ~det.outlier & ~det.swapped[..., None]
    resid = (det.xy - gt)[plain]
    assert abs(resid.std() - 3.0) < 0.1
    assert abs(det.swapped.mean() - 0.05) < 0.01
    assert abs(det.outlier.mean() - 0.02) < 0.004
    occluded = ~np.where(det.swapped[..., None], visible[..., [0, 2, 1, 4, 3, 6, 5, 8, 7, 10, 9, 12, 11, 14, 13, 16,
                                                                  15]], visible)
    assert abs(det.dropped[occluded].mean() - 0.5) < 0.03
    assert not det.dropped[~occluded].any()
    assert np.isnan(det.xy[det.dropped]).all() and (det.confidence[det.dropped] == 0).all()
    ok = plain & ~det.dropped
    assert det.confidence[det.outlier & visible & ~det.swapped[..., None]].mean() < 0.1 < det.confidence[ok].mean()
    again = simulate_detections(gt, visible, s, np.random.default_rng(9))
    assert np.array_equal(np.nan_to_num(again.xy), np.nan_to_num(det.xy))


# --- the stage door ----------------------------------------------------------------------------------------------

def test_triangulate_bout_end_to_end() -> None:
    rig = ring_rig(dist=(-0.1, 0.02, 0.0, 0.0, 0.0))
    rng = np.random.default_rng(10)
    n_t = 90
    truth = np.stack([_skeleton(n_t)[:, 0], _skeleton(n_t)[:, 0] + [1.0, 0.5, 0.0]], axis=1)  # (T, P=2, 17, 3)
    px = np.stack([cam.project(truth) for cam in rig])  # (C, T, P, 17, 2) distorted
    px = px + rng.normal(0, 0.5, px.shape)
    conf = np.full(px.shape[:-1], 0.9)
    conf[:, 30:60, 1, 9] = 0.0  # person 1's wrist seen only by camera 0 for a second
    conf[0, 30:60, 1, 9] = 0.9
    rows = [(t, p, c) for t in range(n_t) for p in range(2) for c in range(5)]
    t_i, p_i, c_i = (np.array(v) for v in zip(*rows))
    kp = Keypoints2D(frame=t_i + 100, camera=np.array(rig.names)[c_i], track_id=p_i, xy=px[c_i, t_i, p_i],
                     confidence=conf[c_i, t_i, p_i], box=np.zeros((len(rows), 4)))
    assoc = Association(frame=t_i + 100, person_id=p_i, camera=np.array(rig.names)[c_i], row=np.arange(len(rows)),
                        track_id=p_i, n_views=np.full(len(rows), 5), epipolar_error_px=np.zeros(len(rows)),
                        reprojection_error_px=np.zeros(len(rows)))
    out = triangulate_bout(kp, assoc, rig, TriangulationSettings(), fps_hz=FPS, bout="b1")
    assert out.points.shape == (n_t, 2, 17, 3) and out.frame[0] == 100
    tri = out.source == Source.TRIANGULATED
    assert tri.mean() > 0.95
    assert np.linalg.norm(out.points - truth, axis=-1)[tri].max() < 0.01
    assert (out.source[30:60, 1, 9] == Source.EKF).all()
    assert np.linalg.norm(out.points[30:60, 1, 9] - truth[30:60, 1, 9], axis=-1).max() < 0.15
    assert (out.n_views[tri] == 5).all()
    table = out.to_table()
    assert table.num_rows == n_t * 2
    assert table.schema.field("x_m").type.list_size == 17
    src = np.array(table.column("source").combine_chunks().flatten()).reshape(-1, 17)
    assert (src[1::2][30:60, 9] == Source.EKF).all()
