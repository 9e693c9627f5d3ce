"""Cross-view and cross-frame identity association on a synthetic ring scene and on Pose2Sim's real demo data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ringcap.associate import Association, AssociationSettings, associate, read_association, write_association
from ringcap.associate.tracking import centroid_m
from ringcap.associate.views import triangulate_dlt
from ringcap.cameras import Camera, Rig
from ringcap.errors import ConfigError, StageError
from ringcap.io.keypoints2d import Keypoints2D, boxes_from_keypoints

REALDATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "realdata" / "pose2sim-demo-multiperson"
N_FRAMES = 40
OCCLUDED = range(25, 29)  # frames where person A is seen by camera 0 only

# COCO17 joints of a standing person in its body frame (x right, y forward, z up), m.
SKELETON_M = np.array([
    [0.00, 0.08, 1.62], [0.04, 0.06, 1.66], [-0.04, 0.06, 1.66], [0.08, 0.00, 1.64], [-0.08, 0.00, 1.64],
    [0.20, 0.00, 1.42], [-0.20, 0.00, 1.42], [0.28, 0.10, 1.15], [-0.28, 0.10, 1.15], [0.22, 0.30, 1.25],
    [-0.22, 0.30, 1.25], [0.12, 0.00, 0.95], [-0.12, 0.00, 0.95], [0.13, 0.05, 0.50], [-0.13, 0.05, 0.50],
    [0.13, 0.00, 0.08], [-0.13, 0.00, 0.08]])


def _camera(name: str, eye: np.ndarray, target: np.ndarray, size: tuple[int, int] = (1280, 720)) -> Camera:
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    R = np.stack([right, np.cross(forward, right), forward])
    f = size[0] / 2 / np.tan(np.radians(35.0))
    K = np.array([[f, 0, size[0] / 2], [0, f, size[1] / 2], [0, 0, 1]])
    return Camera(name, K, np.array([-0.08, 0.02, 0.0005, -0.0003, 0.0]), R, -R @ eye, size)


def ring_rig(n: int = 4) -> Rig:
    angles = 2 * np.pi * (np.arange(n) + 0.125) / n
    return Rig(tuple(_camera(f"cam{i}", np.array([5 * np.cos(a), 5 * np.sin(a), 2.4]), np.array([0.0, 0.0, 1.0]))
                     for i, a in enumerate(angles)))


def _pose(start: np.ndarray, end: np.ndarray, frame: int, phase: float) -> np.ndarray:
    """(17, 3) m: the skeleton walking from ``start`` to ``end`` (facing its direction), arms swinging."""
    pos = start + (end - start) * frame / (N_FRAMES - 1)
    heading = np.arctan2(*(end - start)[:2][::-1]) - np.pi / 2
    c, s = np.cos(heading), np.sin(heading)
    body = SKELETON_M.copy()
    body[[9, 10], 1] += 0.15 * np.sin(0.4 * frame + phase) * np.array([1, -1])  # punches in and out
    return body @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]]) + np.array([pos[0], pos[1], 0.0])


def synthetic_scene(seed: int = 0, third_person: bool = False) -> tuple[Rig, Keypoints2D, np.ndarray]:
    """A ring with two persons walking past each other, a floating distractor seen consistently by every camera,
    stray detections in one camera, and an occlusion of person A. Returns (rig, keypoints, truth (N,) with
    0 = A, 1 = B, 2 = optional third person, -1 = distractor or stray)."""
    rng = np.random.default_rng(seed)
    rig = ring_rig()
    distractor = rng.uniform([-0.4, 1.6, 1.3], [0.4, 2.4, 2.0], (17, 3))  # floats 1.3 m above the canvas
    rows: list[tuple[int, str, np.ndarray, int]] = []
    for f in range(N_FRAMES):
        people = {0: _pose(np.array([-1.6, -0.3]), np.array([1.6, -0.3]), f, 0.0),
                  1: _pose(np.array([1.6, 0.3]), np.array([-1.6, 0.3]), f, 1.0), -1: distractor}
        if third_person and 5 <= f < 15:
            people[2] = _pose(np.array([-2.5, 2.5]), np.array([-2.5, 2.6]), f, 2.0)
        frame_rows = []
        for c, cam in enumerate(rig):
            for who, joints in people.items():
                if who == 0 and f in OCCLUDED and c != 0:
                    continue
                if who == 2 and c > 1:
                    continue
                frame_rows.append((f, cam.name, cam.project(joints) + rng.normal(0, 1.0, (17, 2)), who))
            if c == 2:  # strays: random boxes of keypoints that match nothing
                stray = rng.uniform([100, 100], [1100, 600]) + rng.normal(0, 60, (17, 2))
                frame_rows.append((f, cam.name, stray, -1))
        order = rng.permutation(len(frame_rows))  # detection order carries no identity
        rows += [frame_rows[i] for i in order]
    xy = np.stack([r[2] for r in rows]).astype(np.float32)
    conf = rng.uniform(0.6, 0.95, xy.shape[:2]).astype(np.float32)
    kp = Keypoints2D(frame=np.array([r[0] for r in rows]), camera=np.array([r[1] for r in rows]),
                     track_id=np.full(len(rows), -1), xy=xy, confidence=conf, box=boxes_from_keypoints(xy, conf))
    return rig, kp, np.array([r[3] for r in rows])


def _id_map(assoc: Association, truth: np.ndarray) -> dict[int, int]:
    """Output person id -> the single truth id of all its rows (asserts there is exactly one: no swaps)."""
    mapping = {}
    for pid in range(assoc.n_persons):
        ids = set(truth[assoc.row[assoc.person_id == pid]].tolist())
        assert len(ids) == 1, f"person {pid} mixes truth ids {ids}"
        mapping[pid] = ids.pop()
    return mapping


def test_synthetic_ring_ids_stable_distractor_rejected_single_view_kept() -> None:
    rig, kp, truth = synthetic_scene()
    assoc = associate(kp, rig, AssociationSettings())
    mapping = _id_map(assoc, truth)
    assert sorted(mapping.values()) == [0, 1]  # both persons, the distractor is no person
    predicted = np.full(len(kp), -1)
    predicted[assoc.row] = [mapping[p] for p in assoc.person_id]
    real = truth >= 0
    assert np.mean(predicted[real] == truth[real]) == 1.0  # every detection of A and B, with the right id
    assert (predicted[~real] == -1).all()  # no distractor or stray row associated
    # during the occlusion A is 2D-only evidence in camera 0
    a_id = next(p for p, t in mapping.items() if t == 0)
    occl = assoc.select((assoc.person_id == a_id) & np.isin(assoc.frame, list(OCCLUDED)))
    assert len(occl) == len(OCCLUDED) and (occl.camera == "cam0").all() and (occl.n_views == 1).all()
    assert np.isnan(occl.epipolar_error_px).all()
    multi = assoc.select(assoc.n_views > 1)
    assert np.nanmedian(multi.epipolar_error_px) < 3.0  # 1 px noise
    # one row per (frame, person, camera)
    keys = np.stack([assoc.frame, assoc.person_id, np.unique(assoc.camera, return_inverse=True)[1]], axis=1)
    assert len(np.unique(keys, axis=0)) == len(assoc)


def test_extra_person_beyond_n_persons_rejected() -> None:
    rig, kp, truth = synthetic_scene(seed=1, third_person=True)
    everyone = associate(kp, rig, AssociationSettings())
    assert sorted(_id_map(everyone, truth).values()) == [0, 1, 2]
    two = associate(kp, rig, AssociationSettings(n_persons=2))
    assert sorted(_id_map(two, truth).values()) == [0, 1]  # the weakly supported third is cut


def test_floor_test_is_what_rejects_the_floating_distractor() -> None:
    rig, kp, truth = synthetic_scene(seed=2)
    assoc = associate(kp, rig, AssociationSettings(max_floor_clearance_m=None))
    assert -1 in _id_map(assoc, truth).values()  # without the floor test the consistent distractor survives


def test_association_table_round_trip(tmp_path: Path) -> None:
    rig, kp, _ = synthetic_scene(seed=3)
    assoc = associate(kp.select(kp.frame < 10), rig, AssociationSettings())
    path = tmp_path / "assoc.parquet"
    write_association(assoc, path, {"bout": "b01"})
    back = read_association(path)
    for name in ("frame", "person_id", "camera", "row", "track_id", "n_views", "epipolar_error_px"):
        np.testing.assert_array_equal(getattr(back, name), getattr(assoc, name))


def test_errors_name_the_cause() -> None:
    rig, kp, _ = synthetic_scene(seed=4)
    with pytest.raises(StageError, match="cam3"):
        associate(kp, rig.subset(["cam0", "cam1", "cam2"]), AssociationSettings())
    with pytest.raises(ConfigError, match="max_epipolar_px"):
        AssociationSettings(max_epipolar_px=0)


def test_weighted_dlt_recovers_points() -> None:
    rig = ring_rig()
    P = rig.projection_matrices()
    xy = rig.project(SKELETON_M, distort=False)
    weight = np.ones(xy.shape[:2])
    weight[1:, 3] = 0  # joint 3 seen by one camera only: NaN
    out = triangulate_dlt(P, xy, weight)
    assert np.isnan(out[3]).all()
    np.testing.assert_allclose(np.delete(out, 3, axis=0), np.delete(SKELETON_M, 3, axis=0), atol=1e-6)


@pytest.mark.realdata
def test_real_pose2sim_two_persons_stable_distractor_rejected() -> None:
    if not (REALDATA / "calibration" / "Calib.qca.txt").is_file():
        pytest.skip(f"real data absent: {REALDATA} (../shared/realdata is not checked out)")
    from ringcap.io.calibration import read_calibration
    from ringcap.io.keypoint_json import read_openpose_dir

    rig = read_calibration(REALDATA / "calibration" / "Calib.qca.txt")
    kp = Keypoints2D.concat(read_openpose_dir(REALDATA / "pose_openpose_body25" / f"{c}_json", c) for c in rig.names)
    assoc = associate(kp, rig, AssociationSettings(n_persons=2))
    assert assoc.n_persons == 2
    # The planted distractor carries confidence exactly 1.0 on every joint it has: none of its rows may survive.
    planted = np.array([np.all(c[c > 0] == 1.0) for c in kp.confidence])
    assert planted.sum() >= 300 and not planted[assoc.row].any()
    usable = ~planted & ((kp.confidence >= 0.2).sum(axis=1) >= 5)
    assert np.isin(np.flatnonzero(usable), assoc.row).mean() > 0.9  # nearly all real detections associated
    P = rig.projection_matrices()
    names = list(rig.names)
    for pid in range(2):
        mine = assoc.for_person(pid)
        assert np.unique(mine.frame).tolist() == list(range(100))  # present in every frame, one id throughout
        centroids = []
        for f in range(100):
            rows = mine.select((mine.frame == f) & (mine.n_views > 1))
            if len(rows) < 2:
                continue
            cams = [names.index(c) for c in rows.camera]
            xy = np.stack([rig.cameras[c].undistort_points(kp.xy[r].astype(float)) for c, r in zip(cams, rows.row)])
            joints = triangulate_dlt(P[cams], xy, np.where(np.isfinite(xy[..., 0]), kp.confidence[rows.row], 0))
            centroids.append((f, centroid_m(joints)))
        frames = np.array([f for f, _ in centroids])
        steps = np.linalg.norm(np.diff(np.stack([c for _, c in centroids]), axis=0), axis=1) / np.diff(frames)
        assert len(centroids) >= 90 and steps.max() < 0.2  # 60 fps: a swap would jump metres
    median_epi = float(np.nanmedian(assoc.epipolar_error_px))
    print(f"pose2sim demo: median epipolar error {median_epi:.1f} px over {int((assoc.n_views > 1).sum())} rows")
    assert median_epi < 15.0


def test_grouping_refuses_inconsistent_cycles_and_two_rows_of_one_camera() -> None:
    from ringcap.associate.views import FrameDetections, group_detections

    # detections 0, 1, 2 in cameras 0, 1, 2: 0-1 and 1-2 match well, 0-2 contradicts -> no 3-view group
    det = FrameDetections(np.arange(4), np.array([0, 1, 2, 2]), np.zeros((4, 17, 2)), np.ones((4, 17)),
                          np.zeros((4, 2)))
    cost = np.full((4, 4), np.inf)
    for i, j, c in ((0, 1, 2.0), (1, 2, 3.0), (0, 2, 90.0), (1, 3, 4.0), (0, 3, 5.0)):
        cost[i, j] = cost[j, i] = c
    groups = sorted(sorted(g.tolist()) for g in group_detections(det, cost, AssociationSettings()))
    assert [0, 1, 2] not in groups and all(len(set(det.cam[g])) == len(g) for g in groups)
    # detection 3 (camera 2) agrees with both 0 and 1 and so completes their group instead of 2
    assert [0, 1, 3] in groups and [2] in groups


def _two_view_scene(track_ids: bool, seed: int = 0, n_frames: int = 40
                    ) -> tuple[Rig, Keypoints2D, np.ndarray, np.ndarray]:
    """Two cameras with a baseline along x; person B stands 1 m from A along x, i.e. along the baseline, in
    frames 10..29 (and walks into and out of that line around them). A joint of B then lies in the epipolar plane
    of the same joint of A: the wrong cross-view pairing (A in cam0 with B in cam1) is exactly as consistent as the
    right one, and triangulates to plausible ghosts 0.3-0.7 m away. Only the per-view track ids, linked in the
    unambiguous frames, tell the pairings apart. Returns (rig, keypoints, truth per row, ambiguous frames)."""
    rng = np.random.default_rng(seed)
    rig = Rig((_camera("cam0", np.array([-4.0, -4.0, 2.4]), np.array([0.0, 0.0, 1.0])),
               _camera("cam1", np.array([4.0, -4.0, 2.4]), np.array([0.0, 0.0, 1.0]))))
    ids = {(0, "cam0"): 7, (0, "cam1"): 3, (1, "cam0"): 2, (1, "cam1"): 9}  # no numbering shared across views
    rows: list[tuple[int, str, np.ndarray, int]] = []
    for f in range(n_frames):
        a = np.array([-0.6, -0.4 + 0.02 * f, 0.0])
        off_y = 0.8 * np.clip(abs(f - 19.5) - 10.0, 0.0, 5.0) / 5.0  # 0 in frames 10..29
        people = {0: SKELETON_M + a, 1: SKELETON_M + a + np.array([1.0, off_y, 0.0])}
        frame_rows = [(f, cam.name, cam.project(j) + rng.normal(0, 0.5, (17, 2)), who)
                      for cam in rig for who, j in people.items()]
        rows += [frame_rows[i] for i in rng.permutation(len(frame_rows))]
    xy = np.stack([r[2] for r in rows]).astype(np.float32)
    conf = rng.uniform(0.7, 0.95, xy.shape[:2]).astype(np.float32)
    tid = np.array([ids[(r[3], r[1])] if track_ids else -1 for r in rows])
    kp = Keypoints2D(frame=np.array([r[0] for r in rows]), camera=np.array([r[1] for r in rows]), track_id=tid,
                     xy=xy, confidence=conf, box=boxes_from_keypoints(xy, conf))
    return rig, kp, np.array([r[3] for r in rows]), np.arange(10, 30)


def _row_accuracy(assoc: Association, truth: np.ndarray, n_rows: int) -> np.ndarray:
    """(N,) bool: the row was associated to the output person that (by majority) is its true person."""
    ok = np.zeros(n_rows, bool)
    for pid in range(assoc.n_persons):
        rows = assoc.row[assoc.person_id == pid]
        vals, counts = np.unique(truth[rows], return_counts=True)
        ok[rows[truth[rows] == vals[np.argmax(counts)]]] = True
    return ok


def test_two_views_ambiguous_along_baseline_resolved_by_track_continuity() -> None:
    rig, kp, truth, ambiguous = _two_view_scene(track_ids=True)
    assoc = associate(kp, rig, AssociationSettings(n_persons=2))
    mapping = _id_map(assoc, truth)  # no person mixes the two boxers
    assert sorted(mapping.values()) == [0, 1]
    assert len(assoc) == len(kp) and (assoc.n_views == 2).all()  # every detection, always in a 2-view group
    # The control: the same scene without per-view ids is geometrically undecidable in the ambiguous frames.
    rig, kp_anon, truth, _ = _two_view_scene(track_ids=False)
    anon = associate(kp_anon, rig, AssociationSettings(n_persons=2))
    in_ambiguous = np.isin(kp_anon.frame, ambiguous)
    assert _row_accuracy(anon, truth, len(kp_anon))[in_ambiguous].mean() < 0.9


def test_person_back_after_a_long_absence_keeps_its_id() -> None:
    """Person A leaves every view for 17 frames (longer than reid_max_gap_frames) and comes back 1.4 m away: the
    online tracker starts a new track, which the per-view ids merge into A's."""
    rig, kp, truth = synthetic_scene(seed=5)
    keep = (truth >= 0) & ~((truth == 0) & (kp.frame >= 5) & (kp.frame < 22))
    settings = AssociationSettings(n_persons=2, reid_max_gap_frames=10)
    tid = np.where(truth >= 0, truth + 10 * np.unique(kp.camera, return_inverse=True)[1], -1)
    sub = Keypoints2D(kp.frame, kp.camera, tid, kp.xy, kp.confidence, kp.box).select(keep)
    assoc = associate(sub, rig, settings)
    mapping = _id_map(assoc, truth[keep])
    assert sorted(mapping.values()) == [0, 1] and len(assoc) == keep.sum()
    # Without per-view ids (an imported 2D source) the stretch after the gap continues A's path in time: merged into
    # A by time, not dropped as a third person by n_persons = 2.
    anon = associate(kp.select(keep), rig, settings)
    assert sorted(_id_map(anon, truth[keep]).values()) == [0, 1] and len(anon) == keep.sum()
    # The control: without n_persons nothing says there are two people, and the stretch stays a person of its own.
    free = associate(kp.select(keep), rig, AssociationSettings(reid_max_gap_frames=10))
    assert len(np.unique(free.person_id)) == 3


def _moved_rig(rig: Rig, rotation: np.ndarray, shift: np.ndarray) -> Rig:
    """The same cameras in a world moved by X' = rotation X + shift."""
    return Rig(tuple(Camera(c.name, c.K, c.dist, c.R @ rotation.T, c.t - c.R @ rotation.T @ shift, c.image_size)
                     for c in rig))


@pytest.mark.parametrize("rotation", [np.eye(3), np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])],
                         ids=["floor_raised", "z_sideways"])
def test_association_does_not_depend_on_the_world_frame(rotation: np.ndarray) -> None:
    """The scene's calibration expressed in another world (the floor 1.2 m above z = 0, or z lying along the floor
    as a checkerboard calibration leaves it): the same people, rows and distractor rejection as in the upright
    world -- the ankle level and the vertical come from the people and the cameras, not from z = 0."""
    rig, kp, truth = synthetic_scene(seed=1)
    settings = AssociationSettings(n_persons=2)
    upright = associate(kp, rig, settings)
    moved = associate(kp, _moved_rig(rig, rotation, np.array([0.3, -0.2, 1.2])), settings)
    assert sorted(_id_map(moved, truth).values()) == [0, 1]
    np.testing.assert_array_equal(np.sort(moved.row), np.sort(upright.row))
    free = associate(kp, _moved_rig(rig, rotation, np.array([0.3, -0.2, 1.2])), AssociationSettings())
    assert -1 not in _id_map(free, truth).values()  # the floating distractor is still rejected
