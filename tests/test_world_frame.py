"""Issue 15's invariance: a bout whose calibration is moved to another world frame (rotated 10 deg off vertical,
turned 40 deg about the vertical, the floor at z = -1.3 m) gives the same association, triangulation and fit as the
original, once mapped back. The floor and the physics are tests/test_ground.py's and tests/test_physics.py's."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from ringcap.associate import AssociationSettings, associate
from ringcap.body import load_body_model
from ringcap.cameras import Camera, Rig
from ringcap.fit import FitSettings, fit_bout, load_priors
from ringcap.io.calibration import read_calibration, write_calibration
from ringcap.io.ground_truth import KIND_KEYPOINTS2D, read_ground_truth
from ringcap.io.keypoints2d import Keypoints2D
from ringcap.source2d import noisy_keypoints_from_ground_truth, stable_seed
from ringcap.triangulate.noise import NoiseSettings
from ringcap.triangulate.stage import Joints3D, TriangulationSettings, triangulate_bout

torch.set_num_threads(1)
FPS = 30.0
FIT_FRAMES = 16  # the fit runs on the first frames only (two windows of 10, overlapping by 4: the cross-fade too)


def moved_world() -> tuple[np.ndarray, np.ndarray]:
    """The issue's other world frame: (R (3, 3), t (3,)) with x_moved = R x + t (the old origin, on the synthetic
    floor, goes to z = -1.3 m)."""
    rot = Rotation.from_euler("z", 40, degrees=True) * Rotation.from_euler("x", 10, degrees=True)
    return rot.as_matrix(), np.array([0.7, -2.1, -1.3])


def moved_rig(rig: Rig, rot: np.ndarray, t: np.ndarray) -> Rig:
    """The same cameras seen from the moved world: x_cam = R_c x + t_c = R_c rot^T (x_moved - t) + t_c."""
    return Rig(tuple(Camera(c.name, c.K, c.dist, c.R @ rot.T, c.t - c.R @ rot.T @ t, c.image_size) for c in rig))


def back(points: np.ndarray, rot: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(..., 3) moved-world points -> the original world's."""
    return (points - t) @ rot


@pytest.fixture(scope="module")
def worlds(tiny_synthetic_bout, tmp_path_factory):
    """The tiny bout's 2D (its true 2D through the noise model, as source2d ``ground_truth`` makes it) and its rig in
    both world frames, each through the calibration files the workflow reads (the sheet's TOML, then ingest's
    OpenCV JSON)."""
    tmp = tmp_path_factory.mktemp("world_frame")
    rig = read_calibration(tiny_synthetic_bout / "calibration.toml")
    rot, t = moved_world()
    write_calibration(moved_rig(rig, rot, t), tmp / "moved.toml", "toml")
    rigs = {}
    for name, path in (("original", tiny_synthetic_bout / "calibration.toml"), ("moved", tmp / "moved.toml")):
        write_calibration(read_calibration(path), tmp / f"{name}.json", "opencv_json")  # as ingest does
        rigs[name] = read_calibration(tmp / f"{name}.json", "opencv_json")
    # the moved calibration really is another world: cameras elsewhere, the same images
    assert np.abs(rigs["moved"].projection_matrices() - rigs["original"].projection_matrices()).max() > 0.1
    probe = np.array([[0.3, -0.2, 1.1]])
    np.testing.assert_allclose(rigs["moved"].project(probe @ rot.T + t), rigs["original"].project(probe), atol=1e-6)
    table = read_ground_truth(tiny_synthetic_bout / "ground_truth" / "keypoints2d.parquet", KIND_KEYPOINTS2D)
    keypoints = Keypoints2D.concat(noisy_keypoints_from_ground_truth(table, cam, NoiseSettings(),
                                                                     stable_seed("tiny", cam))
                                   for cam in rig.names)
    return keypoints, rigs, rot, t


@pytest.fixture(scope="module")
def reconstructions(worlds):
    """World name -> (association, triangulation) of the same 2D."""
    keypoints, rigs, _, _ = worlds
    out = {}
    for name, rig in rigs.items():
        association = associate(keypoints, rig, AssociationSettings(n_persons=2))
        out[name] = association, triangulate_bout(keypoints, association, rig, TriangulationSettings(),
                                                  fps_hz=FPS, bout="tiny")
    return out


def test_triangulation_is_the_same_in_a_moved_world_frame(worlds, reconstructions):
    _, _, rot, t = worlds
    (assoc_a, original), (assoc_b, moved) = reconstructions["original"], reconstructions["moved"]
    for field in ("frame", "person_id", "camera", "row"):
        np.testing.assert_array_equal(getattr(assoc_a, field), getattr(assoc_b, field))
    np.testing.assert_array_equal(moved.source, original.source)  # the same outliers, splines and EKF fills
    np.testing.assert_array_equal(moved.views_used, original.views_used)
    assert (original.source == 1).mean() > 0.5  # mostly triangulated: a real comparison
    found = np.isfinite(original.points).all(axis=-1)
    np.testing.assert_array_equal(np.isfinite(moved.points).all(axis=-1), found)
    deviation = np.linalg.norm(back(moved.points, rot, t) - original.points, axis=-1)[found]
    assert deviation.max() < 1e-6, deviation.max()  # (m; the issue asks for 2 mm)
    np.testing.assert_allclose(moved.reproj_error_px[found], original.reproj_error_px[found], atol=1e-6)
    # in the moved world's own coordinates the joints are metres away: the comparison is not trivial
    assert np.abs(moved.points - original.points)[found].max() > 1.0


def _first_frames(joints: Joints3D, n: int) -> Joints3D:
    return replace(joints, frame=joints.frame[:n], points=joints.points[:n], source=joints.source[:n],
                   reproj_error_px=joints.reproj_error_px[:n], views_used=joints.views_used[:n])


def test_fit_is_the_same_in_a_moved_world_frame(worlds, reconstructions):
    """The default (float32) fit, over two cross-faded windows: nothing in it (initial root, the optimiser's steps,
    L_smooth, the cross-fade, float32 rounding) depends on the world frame."""
    keypoints, rigs, rot, t = worlds
    body, priors = load_body_model(), load_priors()
    settings = FitSettings(shape_frames=6, chunk_frames=10, overlap_frames=4)
    fits = {}
    for name, rig in rigs.items():
        association, joints = reconstructions[name]
        fits[name] = fit_bout(_first_frames(joints, FIT_FRAMES), keypoints, association, rig, body, priors,
                              settings, FPS, bout="tiny")
    original, moved = fits["original"], fits["moved"]
    assert original.joints_coco17.shape == (FIT_FRAMES, 2, 17, 3)
    for field in ("joints_coco17", "joints_smpl24"):
        a, b = getattr(original, field), back(getattr(moved, field), rot, t)
        assert np.isfinite(a).all()
        deviation = np.linalg.norm(b - a, axis=-1).max()
        assert deviation < 1e-4, (field, deviation)  # m (the issue asks for 2 mm; float32 rounding is ~1e-6)
    np.testing.assert_allclose(moved.betas, original.betas, atol=1e-5)
    np.testing.assert_allclose(moved.body_pose, original.body_pose, atol=1e-4)
    # the root: turned by the world's rotation; the translation: the pelvis moved with the world
    roots = Rotation.from_rotvec(moved.global_orient.reshape(-1, 3)).as_matrix()
    expected = rot @ Rotation.from_rotvec(original.global_orient.reshape(-1, 3)).as_matrix()
    assert np.abs(roots - expected).max() < 1e-4
    np.testing.assert_allclose(back(moved.joints_smpl24[:, :, 0], rot, t), original.joints_smpl24[:, :, 0],
                               atol=1e-4)
    # the fit follows its evidence in both (a fit gone astray in both worlds alike would also agree)
    _, joints = reconstructions["original"]
    ok = joints.source[:FIT_FRAMES] == 1
    assert np.median(np.linalg.norm(original.joints_coco17 - joints.points[:FIT_FRAMES], axis=-1)[ok]) < 0.1
