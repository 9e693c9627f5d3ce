"""ringcap.ground: the floor from standing feet (in any world frame), the sheet's floor, refusals and warnings."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ringcap.body import forward_numpy, load_body_model
from ringcap.errors import ConfigError, StageError
from ringcap.ground import (GroundSettings, body_foot_reference, estimate_ground, floor_frame, parse_floor,
                            read_joints3d, world_to_floor_of)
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


@pytest.fixture(scope="module")
def coco(body):
    """Two synthetic boxers over 4 s: COCO-17 joints (T, 2, 17, 3) m with 5 mm triangulation-like noise; the floor
    is z = 0 (their soles stand on it)."""
    shapes, _ = make_boxers(body, 2, np.random.default_rng(4))
    motion = generate_motion(shapes, 4.0, FPS, 4)
    joints = []
    for b in motion.boxers:
        _, _, c = forward_numpy(body, np.repeat(b.shape.betas[None], len(b.transl), 0), b.global_orient,
                                b.body_pose, b.transl)
        joints.append(c)
    points = np.stack(joints, axis=1)
    return points + np.random.default_rng(0).normal(0.0, 0.005, points.shape)


def run(points, settings=GroundSettings(), sheet=None, reference=(0.1, 0.9)):
    usable = np.all(np.isfinite(points), axis=-1)
    return estimate_ground(points, usable, np.full(usable.shape, 4), np.arange(points.shape[1]), FPS, settings,
                           reference, sheet, bout="b1", camset="all")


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
