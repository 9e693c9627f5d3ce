"""ringcap.ground: the floor from standing feet (in any world frame), the sheet's floor, refusals and warnings."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ringcap.body import forward_numpy, load_body_model
from ringcap.errors import ConfigError, StageError
from ringcap.ground import (GroundSettings, body_foot_reference, estimate_ground, floor_frame, parse_floor,
                            read_joints3d, world_to_floor_of)
from ringcap.ground.feet import lowest_foot_points
from ringcap.ground.feet3d import FootPoints, triangulate_feet
from ringcap.synth.bodies import make_boxers
from ringcap.synth.motion import generate_motion

FPS = 30.0


def moved_world() -> tuple[np.ndarray, np.ndarray]:
    """The issue's other world frame: rotated 10 deg off vertical, turned 40 deg about it, floor at z = -1.3 m.
    Returns (R (3, 3), t (3,)) with x_new = R x + t."""
    rot = Rotation.from_euler("z", 40, degrees=True) * Rotation.from_euler("x", 10, degrees=True)
    return rot.as_matrix(), np.array([0.7, -2.1, -1.3])


def moved(points: np.ndarray, rot: np.ndarray, t: np.ndarray) -> np.ndarray:
    return points @ rot.T + t


@pytest.fixture(scope="module")
def body():
    return load_body_model()


@pytest.fixture(scope="module")
def reference(body):
    return body_foot_reference(body)


def foot_vertices(body) -> list[int]:
    """Mesh vertices standing for the FOOT6 keypoints (big toe, small toe, heel; left, right): on the rest pose's
    sole (canonical frame, Y up), the foremost medial and lateral ones and the hindmost, per foot."""
    zeros = np.zeros((1, 3))
    verts, _, coco = forward_numpy(body, np.zeros((1, body.num_betas)), zeros, np.zeros((1, 23, 3)), zeros)
    verts, coco = verts[0], coco[0]
    sole = verts[:, 1].min()
    horizontal = (coco[0] - coco[11:13].mean(axis=0)) * [1.0, 0.0, 1.0]
    forward = horizontal / np.linalg.norm(horizontal)  # nose ahead of the hips
    out = []
    for ankle in (coco[15], coco[16]):  # left, right
        near = (np.linalg.norm(verts - ankle, axis=1) < 0.3) & (verts[:, 1] < sole + 0.01)
        idx = np.flatnonzero(near)
        ahead, medial = verts[idx] @ forward, -np.abs(verts[idx, 0])
        front = ahead > ahead.max() - 0.04
        out += [int(idx[front][np.argmax(medial[front])]), int(idx[front][np.argmin(medial[front])]),
                int(idx[np.argmin(ahead)])]
    return out


@pytest.fixture(scope="module")
def bodies(body):
    """Two synthetic boxers over 4 s on the floor z = 0 (their soles stand on it): COCO-17 joints (T, 2, 17, 3) m
    with 5 mm triangulation-like noise, and FOOT6 foot points (T, 2, 6, 3) m on their soles with the same noise."""
    shapes, _ = make_boxers(body, 2, np.random.default_rng(4))
    motion = generate_motion(shapes, 4.0, FPS, 4)
    feet_idx = foot_vertices(body)
    joints, feet = [], []
    for b in motion.boxers:
        v, _, c = forward_numpy(body, np.repeat(b.shape.betas[None], len(b.transl), 0), b.global_orient,
                                b.body_pose, b.transl)
        joints.append(c)
        feet.append(v[:, feet_idx])
    points, foot_points = np.stack(joints, axis=1), np.stack(feet, axis=1)
    return (points + np.random.default_rng(0).normal(0.0, 0.005, points.shape),
            foot_points + np.random.default_rng(1).normal(0.0, 0.005, foot_points.shape))


@pytest.fixture(scope="module")
def coco(bodies):
    return bodies[0]


def run(points, settings=GroundSettings(), sheet=None, reference=(0.1, 0.9), feet=None):
    usable = np.all(np.isfinite(points), axis=-1)
    return estimate_ground(points, usable, np.full(usable.shape, 4), np.arange(points.shape[1]), FPS, settings,
                           reference, sheet, bout="b1", camset="all", feet=feet)


def foot_points(points: np.ndarray, views: int = 4) -> FootPoints:
    return FootPoints(points, np.where(np.isfinite(points).all(axis=-1), views, 0))


def test_body_reference_is_a_plausible_ankle(reference):
    ankle, leg = reference
    assert 0.05 < ankle < 0.15 and 0.6 < leg < 1.1


def test_floor_found_at_z0_from_the_feet(coco, reference):
    ground = run(coco, reference=reference)
    assert ground.source == "feet"
    assert ground.tilt_deg < 1.0
    assert abs(ground.offset_m) < 0.010  # n . x + d = 0 with n ~ +Z: the floor's height is -d
    assert ground.inlier_fraction > 0.5 and ground.residual_mm < 30
    assert ground.inconsistent_persons == []
    assert all(abs(p.foot_height_median_mm) < 15 for p in ground.persons)
    # the floor frame: z = 0 on the floor, origin under the people
    w2f = ground.world_to_floor
    assert np.allclose(w2f[:3, :3] @ w2f[:3, :3].T, np.eye(3))
    assert np.allclose(w2f[2, :3], ground.normal) and np.isclose(w2f[2, 3], ground.offset_m)
    origin = -w2f[:3, :3].T @ w2f[:3, 3]
    centre = np.nanmean(coco[:, :, 11:13].mean(axis=2).reshape(-1, 3), axis=0)
    assert np.linalg.norm(origin[:2] - centre[:2]) < 0.02


def test_floor_found_in_a_moved_world_frame(coco, reference):
    """Calibration and 3D moved (10 deg off vertical, 40 deg about it, floor at -1.3 m): the same floor."""
    rot, t = moved_world()
    original = run(coco, reference=reference)
    ground = run(moved(coco, rot, t), reference=reference)
    assert ground.normal_from == "feet"  # the boxers' feet cover the ring: the tilt is the feet's own
    true_normal = rot @ np.array([0.0, 0.0, 1.0])
    assert np.degrees(np.arccos(np.clip(ground.normal @ true_normal, -1, 1))) < 1.0
    assert abs(ground.tilt_deg - 10.0) < 1.0
    # the true floor passes through t (the old origin) with normal rot @ z: its offset is -n . t
    assert abs(ground.offset_m - (-true_normal @ t)) < 0.010
    # equivariant: the moved floor is the original's, moved
    np.testing.assert_allclose(ground.normal, rot @ original.normal, atol=1e-9)
    # the floor frames agree up to a turn about the vertical: floor heights of any point are equal
    x = coco.reshape(-1, 3)[:50]
    h_orig = (x @ original.world_to_floor[:3, :3].T + original.world_to_floor[:3, 3])[:, 2]
    h_moved = (moved(x, rot, t) @ ground.world_to_floor[:3, :3].T + ground.world_to_floor[:3, 3])[:, 2]
    np.testing.assert_allclose(h_moved, h_orig, atol=1e-6)


def test_foot_keypoints_give_the_floor_in_a_moved_world_frame(bodies, reference):
    """The soles from the foot points (on the mesh's sole), in the issue's moved world: the floor within 1 deg and
    10 mm, whatever the ankle height says (a wrong one moves the ankle method's floor, not this one)."""
    coco, feet = bodies
    rot, t = moved_world()
    wrong_ankle = GroundSettings(ankle_height_m=0.2, foot_keypoints=True)  # 10 cm off: the ankle method is misled
    ground = run(moved(coco, rot, t), wrong_ankle, reference=reference, feet=foot_points(moved(feet, rot, t)))
    assert ground.sole_source == "foot_keypoints" and ground.to_json()["sole_source"] == "foot_keypoints"
    true_normal = rot @ np.array([0.0, 0.0, 1.0])
    assert np.degrees(np.arccos(np.clip(ground.normal @ true_normal, -1, 1))) < 1.0
    assert abs(ground.offset_m - (-true_normal @ t)) < 0.010
    assert ground.inconsistent_persons == [] and all(p.ankle_height_m is None for p in ground.persons)
    assert ground.inlier_fraction > 0.5
    by_ankles = run(moved(coco, rot, t), wrong_ankle, reference=reference)
    assert by_ankles.sole_source == "ankle_minus_body_model"
    assert abs(by_ankles.offset_m - (-true_normal @ t)) > 0.05


def test_without_foot_keypoints_the_ankles_give_the_soles(bodies, reference):
    coco, feet = bodies
    plain = run(coco, reference=reference)
    by_feet = GroundSettings(foot_keypoints=True)
    for missing in (None, foot_points(np.full_like(feet, np.nan))):  # no feet table / a source without feet
        ground = run(coco, by_feet, reference=reference, feet=missing)
        assert ground.sole_source == "ankle_minus_body_model" and not ground.warnings
        assert ground.offset_m == plain.offset_m and all(p.ankle_height_m is not None for p in ground.persons)
    # the default leaves foot keypoints unused (see GroundSettings.foot_keypoints)
    assert run(coco, reference=reference, feet=foot_points(feet)).sole_source == "ankle_minus_body_model"
    sparse = np.full_like(feet, np.nan)
    sparse[:5] = feet[:5]  # too few standing feet with foot keypoints: the ankles, with a warning
    ground = run(coco, by_feet, reference=reference, feet=foot_points(sparse))
    assert ground.sole_source == "ankle_minus_body_model" and ground.offset_m == plain.offset_m
    assert any("foot keypoints" in w for w in ground.warnings)


def test_lowest_foot_points_skip_keypoints_far_from_their_ankle():
    ankles = np.array([[[[0.0, 0.0, 0.1], [0.3, 0.0, 0.1]]]])  # (1, 1, 2, 3): left, right
    feet = np.array([[[[0.1, 0.0, 0.02], [0.1, 0.05, 0.01], [-0.05, 0.0, 0.03],  # left: small toe lowest
                       [0.3, 0.0, -0.5], [0.35, 0.0, 0.04], [np.nan] * 3]]])  # right: big toe 0.6 m off
    views = np.array([[[2, 3, 4, 4, 2, 0]]])
    soles, sole_views = lowest_foot_points(feet, views, ankles, np.array([0.0, 0.0, 1.0]), 0.3, 0.0)
    np.testing.assert_allclose(soles[0, 0], [[0.1, 0.05, 0.01], [0.35, 0.0, 0.04]])
    assert sole_views[0, 0].tolist() == [3, 2]
    soles, _ = lowest_foot_points(feet, views, ankles, np.array([0.0, 0.0, 1.0]), 0.3, 0.01)
    assert soles[0, 0, 0, 2] == pytest.approx(0.0)


def test_triangulate_feet_follows_the_association_rows():
    """Foot points projected into three cameras, rows in the camera set's order (shuffled within a camera),
    triangulated back on the joints' grid; rows that disagree with the association are refused."""
    from support import tiny_rig

    from ringcap.associate.result import Association
    from ringcap.io.feet2d import Feet2D

    rig = tiny_rig(3, size=(640, 480))
    rng = np.random.default_rng(3)
    frames, persons = np.array([10, 11, 12]), np.array([0, 5])
    truth = rng.uniform(-0.5, 0.5, (3, 2, 6, 3)) * [1, 1, 0.1]  # (T, P, 6, 3) m near the floor
    truth[1, 1, 4] = np.nan  # a keypoint nobody saw
    parts, assoc = [], []
    for c, camera in enumerate(rig):
        order = rng.permutation(6)  # (frame, person) pairs in a camera's own row order
        t_idx, p_idx = np.divmod(order, 2)
        xy = camera.project(truth[t_idx, p_idx].reshape(-1, 3)).reshape(6, 6, 2)
        start = sum(len(p) for p in parts)
        parts.append(Feet2D(frames[t_idx], np.full(6, camera.name), np.full(6, -1), xy,
                            np.where(np.isfinite(xy[..., 0]), 0.9, 0.0)))
        assoc += [(frames[t], persons[p], camera.name, start + i) for i, (t, p) in enumerate(zip(t_idx, p_idx))]
    feet = Feet2D.concat(parts)
    f, pid, cam, row = (np.array(v) for v in zip(*assoc))
    association = Association(f, pid, cam, row, np.full(len(f), -1), np.full(len(f), 3), np.zeros(len(f)),
                              np.zeros(len(f)))
    got = triangulate_feet(feet, association, rig, frames, persons, min_confidence=0.1, threshold_px=15.0,
                           per_joint=False)
    np.testing.assert_allclose(got.points, truth, atol=1e-6)
    assert got.views[0, 0].tolist() == [3] * 6 and got.views[1, 1, 4] == 0
    shifted = Association(f, pid, cam, (row + 1) % len(feet), np.full(len(f), -1), np.full(len(f), 3),
                          np.zeros(len(f)), np.zeros(len(f)))
    with pytest.raises(StageError, match="do not match the keypoints2d"):
        triangulate_feet(feet, shifted, rig, frames, persons, min_confidence=0.1, threshold_px=15.0,
                         per_joint=False)


def test_a_person_below_the_floor_is_named(coco, reference):
    """A third person (the first boxer's copy moved 3 m away) whose feet sit 0.3 m below everyone's floor, seen for
    half the bout: the floor stays the others', and he is named inconsistent."""
    third = coco[:, :1] + np.array([3.0, 0.0, -0.3])
    third[: len(third) // 2] = np.nan
    ground = run(np.concatenate([coco, third], axis=1), reference=reference)
    assert abs(ground.offset_m) < 0.010
    assert ground.inconsistent_persons == [2]
    assert -330 < ground.persons[2].foot_height_median_mm < -270
    assert any("person 2" in w and "inconsistent" in w for w in ground.warnings)


def test_people_who_never_stand_still_are_refused(coco, reference):
    settings = GroundSettings(still_speed_m_s=1e-4)
    with pytest.raises(StageError, match=r"bout 'b1'.*camera set 'all'.*standing-foot samples"):
        run(coco, settings, reference=reference)


def test_jumping_feet_are_not_standing(coco, reference):
    jittery = coco.copy()
    jittery[::2, :, 15:17, 2] += 0.3  # every other frame the ankles jump 0.3 m: no foot is still
    with pytest.raises(StageError, match="never stand still"):
        run(jittery, reference=reference)


def test_an_upside_down_calibration_is_warned_about_and_turned_up(coco, reference):
    flip = np.diag([1.0, -1.0, -1.0])  # a rotation: the world's z now points down
    ground = run(moved(coco, flip, np.zeros(3)), reference=reference)
    assert ground.tilt_deg > 179.0
    assert ground.normal @ (flip @ [0, 0, 1.0]) > 0.999  # the normal points up with the people
    assert any("points down" in w for w in ground.warnings)


def test_sheet_floor_wins_and_a_disagreeing_one_is_warned_about(coco, reference):
    ground = run(coco, sheet=parse_floor("z=0.0"), reference=reference)
    assert ground.source == "sheet" and ground.offset_m == 0.0 and not ground.warnings
    assert abs(ground.feet_check["height_over_sheet_floor_m"]) < 0.010
    off = run(coco, sheet=parse_floor("z=-0.35"), reference=reference)
    assert off.source == "sheet" and np.isclose(off.offset_m, 0.35)
    assert any("'b1'" in w and "350 mm above" in w for w in off.warnings)


def test_parse_floor():
    n, d = parse_floor("0,0,2,1")
    np.testing.assert_allclose(n, [0, 0, 1])
    assert d == 0.5
    assert parse_floor("z=-0.13")[1] == pytest.approx(0.13)
    for bad in ("z=", "1,2,3", "0,0,0,1", "up"):
        with pytest.raises(ConfigError, match="nx,ny,nz,d"):
            parse_floor(bad)


def test_floor_frame_puts_the_plane_at_z0():
    n = Rotation.from_euler("y", 20, degrees=True).apply([0, 0, 1.0])
    m = floor_frame(n, -0.5, np.array([1.0, 2.0, 3.0]))
    on_plane = 0.5 * n + np.cross(n, [1.0, 0, 0])  # n . x = 0.5
    assert abs((m[:3, :3] @ on_plane + m[:3, 3])[2]) < 1e-12
    assert world_to_floor_of({"world_to_floor": m.tolist()}).shape == (4, 4)
    with pytest.raises(StageError, match="rigid"):
        world_to_floor_of({"world_to_floor": (2 * np.eye(4)).tolist()})


def test_read_joints3d_fills_a_dense_grid(tmp_path):
    # Frames 0 and 2 of persons 1 and 4 (frame 1 absent), written through the table contract's writer.
    from ringcap.io import tables
    from ringcap.triangulate.stage import KIND, Joints3D, Source

    source = np.zeros((3, 2, 17), np.int8)
    source[0, 0], source[2, 0], source[2, 1] = Source.TRIANGULATED, Source.EKF, Source.SPLINE
    views = np.zeros((3, 2, 17, 3), bool)
    views[0, 0] = True  # three cameras
    views[2, 1, :, :2] = True  # two
    points = np.where((source != Source.MISSING)[..., None], np.array([1.0, 2.0, 3.0]), np.nan)
    joints = Joints3D(np.arange(3), np.array([1, 4]), ("cam01", "cam02", "cam03"), points,
                      np.zeros((3, 2, 17)), views, source)
    path = tmp_path / "t.parquet"
    tables.write(joints.to_table(), path, KIND, {"cameras": list(joints.cameras)})
    frames, persons, points, usable, n_views = read_joints3d(path)
    assert list(frames) == [0, 1, 2] and list(persons) == [1, 4]
    assert np.isnan(points[1]).all() and np.isnan(points[0, 1]).all() and points[2, 1, 0, 2] == 3.0
    assert usable[0, 0].all() and not usable[2, 0].any() and usable[2, 1].all()  # EKF guesses are not usable
    assert n_views[0, 0, 0] == 3 and n_views[2, 1, 0] == 2 and n_views[1].sum() == 0


def test_qa_measures_feet_from_the_ground_stage_s_floor(tmp_path):
    # A floor 1.3 m below the origin, tilted 10 degrees: QA's feet heights are the floor frame's z, not world z.
    import json

    from ringcap.ground import read_floor_plane
    from ringcap.qa.evidence import _lowest_height_m, floor_plane_at

    normal = Rotation.from_euler("x", 10, degrees=True).apply([0.0, 0.0, 1.0])
    offset = 1.3
    path = tmp_path / "ground.json"
    path.write_text(json.dumps({"world_to_floor": floor_frame(normal, offset, np.zeros(3)).tolist()}))
    plane = read_floor_plane(path)
    np.testing.assert_allclose(plane[0], normal, atol=1e-12)
    on_floor = np.cross(normal, [1.0, 0.0, 0.0]) * 0.7 - normal * offset  # a point of the plane
    feet = np.stack([on_floor + normal * 0.05, on_floor + normal * 0.2])  # (2, 3): 5 and 20 cm above it
    assert _lowest_height_m(feet, plane) == pytest.approx(0.05)
    assert _lowest_height_m(feet, floor_plane_at(0.0)) != pytest.approx(0.05, abs=0.1)  # world z is far off
