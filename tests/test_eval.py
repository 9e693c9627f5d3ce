"""ringcap.eval against cases worked out by hand (values in the comments), plus NaN handling."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

from ringcap.eval import (
    accel_error_mm_s2, box_iou, floor_penetration_mm, foot_skating_mm, foot_skating_mm_s, identity_accuracy,
    interpenetration_depth_mm, limb_correct, mpjpe_mm, mpjpe_procrustes_mm, mpjpe_root_aligned_mm, pck, pck05,
    pck10, pcp, segment_distance, tracking_metrics, tracking_metrics_points,
)
from ringcap.joints import COCO17

pytestmark = pytest.mark.filterwarnings("error")  # no RuntimeWarning from NaN reductions, no library noise

RNG = np.random.default_rng(7)
LEFT_HIP, RIGHT_HIP = COCO17.index("left_hip"), COCO17.index("right_hip")


def _poses(*shape: int) -> np.ndarray:
    """Random non-planar poses, (*shape, 17, 3) m, about body-sized."""
    return RNG.normal(scale=0.4, size=(*shape, 17, 3))


# --- 3D joints ----------------------------------------------------------------------------------------------------
def test_mpjpe_constant_offset_is_its_length() -> None:
    gt = _poses(5, 2)
    assert mpjpe_mm(gt + np.array([0.03, 0.04, 0.0]), gt) == pytest.approx(50.0, abs=1e-9)  # |(30, 40, 0)| mm


def test_mpjpe_averages_joints_and_excludes_missing() -> None:
    gt = np.zeros((1, 4, 3))
    pred = gt.copy()
    pred[0, :, 0] = [0.010, 0.030, 0.500, 0.0]  # errors 10, 30, 500, 0 mm
    pred[0, 2] = np.nan  # the 500 mm joint is missing: excluded, not zero
    value, coverage = mpjpe_mm(pred, gt, return_coverage=True)
    assert value == pytest.approx((10 + 30 + 0) / 3)
    assert coverage == pytest.approx(3 / 4)
    gt_missing = gt.copy()
    gt_missing[0, 1] = np.nan  # no ground truth: not evaluable, so not in the coverage either
    assert mpjpe_mm(pred, gt_missing, return_coverage=True) == pytest.approx(((10 + 0) / 2, 2 / 3))
    mask = np.array([True, False, True, True])
    assert mpjpe_mm(pred, gt, mask) == pytest.approx(5.0)
    all_missing = mpjpe_mm(np.full_like(gt, np.nan), gt, return_coverage=True)
    assert np.isnan(all_missing[0]) and all_missing[1] == 0.0


def test_root_aligned_cancels_translation_and_uses_hip_midpoint() -> None:
    gt = _poses(3)
    assert mpjpe_root_aligned_mm(gt + [1.0, -2.0, 0.5], gt, root_index=0) == pytest.approx(0.0, abs=1e-9)
    pred = gt + [1.0, -2.0, 0.5]
    pred[:, LEFT_HIP, 0] += 0.020  # moves the hip midpoint 10 mm: left hip is then 10 mm off, every other joint too
    assert mpjpe_root_aligned_mm(pred, gt, root_index=(LEFT_HIP, RIGHT_HIP)) == pytest.approx(10.0)
    assert mpjpe_root_aligned_mm(pred, gt, root_index=RIGHT_HIP) == pytest.approx(20.0 / 17)
    pred[0, RIGHT_HIP] = np.nan  # no root in frame 0: the whole pose drops out
    value, coverage = mpjpe_root_aligned_mm(pred, gt, (LEFT_HIP, RIGHT_HIP), return_coverage=True)
    assert value == pytest.approx(10.0) and coverage == pytest.approx(2 / 3)


def test_procrustes_removes_similarity_but_not_reflection() -> None:
    gt = _poses(6)
    rot = Rotation.random(6, random_state=3).as_matrix()
    pred = 1.7 * np.einsum("nij,nkj->nki", rot, gt) + RNG.normal(size=(6, 1, 3))
    assert mpjpe_procrustes_mm(pred, gt) == pytest.approx(0.0, abs=1e-7)
    assert mpjpe_mm(pred, gt) > 100.0
    mirrored = gt * [-1.0, 1.0, 1.0]
    assert mpjpe_procrustes_mm(mirrored, gt) > 50.0  # a rotation cannot undo a mirror image


@pytest.mark.parametrize("mirror", [1.0, -1.0], ids=["noisy", "mirrored"])
def test_procrustes_equals_numerical_least_squares_fit(mirror: float) -> None:
    gt = _poses(1)[0]
    pred = gt * [mirror, 1.0, 1.0] + RNG.normal(scale=0.05, size=gt.shape)

    def aligned(x: np.ndarray) -> np.ndarray:
        return np.exp(x[3]) * pred @ Rotation.from_rotvec(x[:3]).as_matrix().T + x[4:]

    def cost(x: np.ndarray) -> float:
        return float(np.sum((aligned(x) - gt) ** 2))

    starts = [np.r_[Rotation.random(random_state=k).as_rotvec(), np.zeros(4)] for k in range(6)]
    fit = min((minimize(cost, x0, method="BFGS", options={"gtol": 1e-10}) for x0 in starts), key=lambda r: r.fun)
    expected_mm = np.linalg.norm(aligned(fit.x) - gt, axis=-1).mean() * 1000
    assert mpjpe_procrustes_mm(pred[None], gt[None]) == pytest.approx(expected_mm, rel=1e-5)


def test_procrustes_fits_on_present_joints_only() -> None:
    gt = _poses(2)
    pred = 0.5 * gt @ Rotation.from_euler("z", 40, degrees=True).as_matrix().T + 3.0
    pred[0, :5] = np.nan
    pred[1, 2:] = np.nan  # two joints left: too few for a fit, the pose is excluded
    value, coverage = mpjpe_procrustes_mm(pred, gt, return_coverage=True)
    assert value == pytest.approx(0.0, abs=1e-7)
    assert coverage == pytest.approx(12 / 34)
    pred = 0.5 * gt @ Rotation.from_euler("z", 40, degrees=True).as_matrix().T + 3.0
    pred[:, 0] += 1.0  # an outlier joint, masked out: the fit and the average both ignore it
    mask = np.arange(17) > 0
    assert mpjpe_procrustes_mm(pred, gt) > 10.0
    assert mpjpe_procrustes_mm(pred, gt, mask) == pytest.approx(0.0, abs=1e-7)


def test_pcp_uses_mean_endpoint_error_against_half_limb_length() -> None:
    gt = np.zeros((3, 2, 3))
    gt[:, 1, 0] = 0.4  # one 0.4 m limb per pose: correct when mean endpoint error <= 0.2 m
    pred = gt.copy()
    pred[0, :, 1] = 0.1  # errors 0.1, 0.1 -> 0.1: correct
    pred[1, 0, 1], pred[1, 1, 1] = 0.25, 0.2  # -> 0.225: wrong
    pred[2, 0, 1] = 0.35  # errors 0.35, 0 -> 0.175: correct although one endpoint is far off
    bones = [(0, 1)]
    np.testing.assert_array_equal(limb_correct(pred, gt, bones)[:, 0], [1.0, 0.0, 1.0])
    assert pcp(pred, gt, bones) == pytest.approx(2 / 3)
    assert pcp(pred, gt, bones, alpha=1.0) == 1.0
    pred[2, 1] = np.nan
    assert pcp(pred, gt, bones, return_coverage=True) == pytest.approx((0.5, 2 / 3))
    assert pcp(pred, gt, bones, count_missing_as_incorrect=True, return_coverage=True) == pytest.approx((1 / 3, 2 / 3))


def test_accel_error_of_constant_acceleration() -> None:
    fps = 50.0
    t = np.arange(10) / fps
    gt = np.repeat(_poses(1), 10, axis=0)  # a still pose
    pred = gt.copy()
    pred[..., 0] += 0.5 * 2.0 * t[:, None] ** 2  # 2 m/s^2 along x -> 2000 mm/s^2 at every interior frame
    assert accel_error_mm_s2(pred, gt, fps) == pytest.approx(2000.0, rel=1e-6)
    assert accel_error_mm_s2(pred + [0.3, 0.0, 0.0], gt, fps) == pytest.approx(2000.0, rel=1e-6)  # offsets cancel
    pred[5] = np.nan  # frame 5 is in the stencils centred on 4, 5, 6: 5 of 8 samples remain
    value, coverage = accel_error_mm_s2(pred, gt, fps, return_coverage=True)
    assert value == pytest.approx(2000.0, rel=1e-6) and coverage == pytest.approx(5 / 8)
    gt_gap = gt.copy()
    gt_gap[5] = np.nan  # no ground truth there: those 3 samples are not evaluable, the other 5 are all covered
    assert accel_error_mm_s2(pred, gt_gap, fps, return_coverage=True) == pytest.approx((2000.0, 1.0), rel=1e-6)
    still = np.ones(10, dtype=bool)
    still[5] = False
    assert accel_error_mm_s2(pred, gt, fps, still[:, None], return_coverage=True)[1] == pytest.approx(1.0)
    multi = np.stack([pred, pred], axis=1)  # (T, P, J, 3)
    assert accel_error_mm_s2(multi, np.stack([gt, gt], axis=1), fps) == pytest.approx(2000.0, rel=1e-6)


# --- 2D keypoints -------------------------------------------------------------------------------------------------
def test_pck_thresholds_scale_with_box_height() -> None:
    gt = np.zeros((1, 5, 2))
    pred = gt.copy()
    pred[0, :, 0] = [5.0, 9.99, 15.0, 30.0, 500.0]  # px; box 200 px -> 10 px at 5 %, 20 px at 10 %
    visible = np.array([[True, True, True, True, False]])  # the 500 px outlier is not visible: not scored
    height = np.array([200.0])
    assert pck05(pred, gt, visible, height) == pytest.approx(2 / 4)
    assert pck10(pred, gt, visible, height) == pytest.approx(3 / 4)
    assert pck(pred, gt, visible, height * 2, 0.05) == pytest.approx(3 / 4)
    pred[0, 0] = np.nan
    assert pck(pred, gt, visible, height, 0.05, return_coverage=True) == pytest.approx((1 / 3, 3 / 4))
    assert pck(pred, gt, visible, height, 0.05, count_missing_as_incorrect=True) == pytest.approx(1 / 4)


# --- tracking / identity ------------------------------------------------------------------------------------------
def _track(n_frames: int, box: list[float], ids: list[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.arange(n_frames), np.asarray(ids), np.tile(box, (n_frames, 1))


def test_one_id_switch_gives_hand_computed_idf1_and_mota() -> None:
    box = [100.0, 50.0, 140.0, 150.0]
    gt = _track(10, box, [1] * 10)
    pred = _track(10, box, [10] * 6 + [20] * 4)
    m = tracking_metrics(*gt, *pred, fps=30.0)
    assert m["id_switches"] == 1
    assert m["idf1"] == pytest.approx(2 * 6 / (2 * 6 + 4 + 4))  # IDTP 6, IDFN 4, IDFP 4
    assert m["mota"] == pytest.approx(1 - 1 / 10)
    assert m["id_switches_per_min"] == pytest.approx(1 / (10 / 30 / 60))
    assert m["motp"] == pytest.approx(0.0)


def test_two_persons_exchanging_ids_are_two_switches() -> None:
    frames = np.repeat(np.arange(10), 2)
    gt_ids = np.tile([1, 2], 10)
    boxes = np.tile([[0.0, 0.0, 10.0, 20.0], [50.0, 0.0, 60.0, 20.0]], (10, 1))
    pred_ids = np.where(frames < 5, gt_ids, 3 - gt_ids) + 10
    m = tracking_metrics(frames, gt_ids, boxes, frames, pred_ids, boxes, fps=10.0, num_frames=600)
    assert m["id_switches"] == 2
    assert m["idf1"] == pytest.approx(0.5)  # IDTP 10 of 20 either way
    assert m["id_switches_per_min"] == pytest.approx(2.0)  # 600 frames at 10 fps = 1 min


def test_iou_threshold_and_missing_boxes() -> None:
    gt = _track(10, [0.0, 0.0, 10.0, 10.0], [1] * 10)
    frames, ids, shifted = _track(10, [5.0, 0.0, 15.0, 10.0], [4] * 10)  # IoU 50/150 = 1/3
    assert box_iou(gt[2][:1], shifted[:1])[0, 0] == pytest.approx(1 / 3)
    strict = tracking_metrics(*gt, frames, ids, shifted, fps=30.0)
    assert strict["mota"] == pytest.approx(1 - (10 + 10) / 10) and strict["num_matches"] == 0
    loose = tracking_metrics(*gt, frames, ids, shifted, iou_threshold=0.3, fps=30.0)
    assert loose["mota"] == pytest.approx(1.0) and loose["motp"] == pytest.approx(2 / 3)
    shifted[3:5] = np.nan  # no detection in frames 3, 4: two misses, not false positives
    gappy = tracking_metrics(*gt, frames, ids, shifted, iou_threshold=0.3, fps=30.0)
    assert (gappy["num_misses"], gappy["num_false_positives"]) == (2, 0)
    assert gappy["recall"] == pytest.approx(0.8)


def test_no_predictions_and_duplicate_ids() -> None:
    gt = _track(5, [0.0, 0.0, 10.0, 10.0], [1] * 5)
    none = (np.zeros(0, int), np.zeros(0, int), np.zeros((0, 4)))
    m = tracking_metrics(*gt, *none, fps=30.0)
    assert (m["num_misses"], m["mota"], m["idf1"]) == (5, 0.0, 0.0)
    assert identity_accuracy(gt[0], gt[1], gt[2][:, :3], none[0], none[1], none[2][:, :3], 0.1) == 0.0
    with pytest.raises(ValueError, match="more than once"):
        tracking_metrics(np.zeros(2, int), np.ones(2, int), gt[2][:2], *gt, fps=30.0)


def _ring(n_frames: int = 40) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Two boxers (ids 0, 1) and a referee (2) in separate boxes over ``n_frames``: frames, ids, boxes, roles."""
    frames = np.repeat(np.arange(n_frames), 3)
    ids = np.tile([0, 1, 2], n_frames)
    boxes = np.tile([[0.0, 0.0, 10.0, 20.0], [50.0, 0.0, 60.0, 20.0], [100.0, 0.0, 110.0, 20.0]], (n_frames, 1))
    return frames, ids, boxes, np.array(["boxer", "boxer", "referee"])[ids]


def test_role_metrics_of_a_clean_run_and_of_a_referee_taking_a_boxers_id() -> None:
    frames, ids, boxes, roles = _ring()
    clean = tracking_metrics(frames, ids, boxes, frames, ids + 100, boxes, fps=30.0, gt_roles=roles)
    assert clean["role_confusion_frac"] == 0.0 and clean["idf1"] == pytest.approx(1.0)
    assert set(clean["per_role"]) == {"boxer", "referee"}
    assert clean["per_role"]["boxer"]["idf1"] == clean["per_role"]["referee"]["idf1"] == pytest.approx(1.0)
    assert clean["per_role"]["boxer"]["num_persons"] == 2
    # Frames 10-14 (N = 5): boxer 0 is missed and the referee carries boxer 0's id 100.
    pred = ids + 100
    stolen = (frames >= 10) & (frames < 15)
    pred[stolen & (ids == 2)] = 100
    keep = ~(stolen & (ids == 0))
    m = tracking_metrics(frames, ids, boxes, frames[keep], pred[keep], boxes[keep], fps=30.0, gt_roles=roles)
    assert m["role_confusion_frames"] == 5
    assert m["role_confusion_frac"] == pytest.approx(5 / (35 + 40 + 40))  # over the matched frames in the ring
    # IDF1's mapping: 100 -> boxer 0 (35 frames), 102 -> referee (35); boxer IDTP 75, IDFN 5, IDFP 5 (100 on the
    # referee); referee IDTP 35, IDFN 5, IDFP 0. The roles add up to the global IDF1.
    assert m["per_role"]["boxer"]["idf1"] == pytest.approx(150 / 160)
    assert m["per_role"]["referee"]["idf1"] == pytest.approx(70 / 75)
    assert m["per_role"]["referee"]["id_switches"] == 2
    assert m["idf1"] == pytest.approx(220 / 235)
    # A boxer and the referee exchanging ids for 5 frames: both sides count.
    swapped = ids + 100
    swapped[stolen & (ids == 0)], swapped[stolen & (ids == 2)] = 102, 100
    m = tracking_metrics(frames, ids, boxes, frames, swapped, boxes, fps=30.0, gt_roles=roles)
    assert m["role_confusion_frac"] == pytest.approx(10 / 120)


def test_role_metrics_of_boxers_only_and_bad_roles() -> None:
    frames, ids, boxes, _ = _ring()
    two = ids < 2
    frames, ids, boxes = frames[two], ids[two], boxes[two]
    plain = tracking_metrics(frames, ids, boxes, frames, ids + 7, boxes, fps=30.0)
    m = tracking_metrics(frames, ids, boxes, frames, ids + 7, boxes, fps=30.0, gt_roles=np.full(len(ids), "boxer"))
    assert set(m["per_role"]) == {"boxer"} and m["role_confusion_frac"] == 0.0
    assert {k: m[k] for k in plain} == plain  # the keys without roles are unchanged
    with pytest.raises(ValueError, match="two roles"):
        tracking_metrics(frames, ids, boxes, frames, ids, boxes, fps=30.0,
                         gt_roles=np.where(frames < 3, "referee", "boxer"))


def test_identity_accuracy_optimal_and_majority_mappings() -> None:
    # True A in frames 0-9, always estimate 1. True B in frames 0-19: estimate 2 (frames 0-3), 3 (4-9), 1 (10-19).
    a_frames, b_frames = np.arange(10), np.arange(20)
    gt_frames = np.concatenate([a_frames, b_frames])
    gt_ids = np.array(["A"] * 10 + ["B"] * 20)
    gt_points = np.concatenate([np.zeros((10, 3)), np.tile([3.0, 0.0, 1.0], (20, 1))])
    pred_ids = np.concatenate([[1] * 10, [2] * 4 + [3] * 6 + [1] * 10])
    pred_points = gt_points + 0.05
    args = (gt_frames, gt_ids, gt_points, gt_frames, pred_ids, pred_points, 0.2)
    assert identity_accuracy(*args) == pytest.approx((10 + 6) / 30)  # A->1, B->3 (one-to-one)
    assert identity_accuracy(*args, mapping="majority") == pytest.approx((10 + 10) / 30)  # A->1, B->1
    far = pred_points.copy()
    far[:5] += 1.0  # A's first five estimates lie beyond 0.2 m: unmatched, so wrong
    acc, coverage = identity_accuracy(gt_frames, gt_ids, gt_points, gt_frames, pred_ids, far, 0.2,
                                      return_coverage=True)
    assert acc == pytest.approx((5 + 6) / 30) and coverage == pytest.approx(25 / 30)


def test_point_tracking_on_poses_with_missing_joints() -> None:
    frames = np.repeat(np.arange(8), 2)
    gt_ids = np.tile([0, 1], 8)
    gt = np.where(gt_ids[:, None, None] == 0, 0.0, 2.0) + _poses(16) * 0.1  # two persons 2 m apart, (16, 17, 3)
    pred = gt.copy()
    pred[:, :10] = np.nan  # half the joints missing: the distance uses the rest
    pred_ids = np.where((frames >= 4) & (gt_ids == 1), 9, gt_ids + 5)  # person 1 changes id once
    m = tracking_metrics_points(frames, gt_ids, gt, frames, pred_ids, pred, 0.3, fps=25.0)
    assert m["id_switches"] == 1 and m["mota"] == pytest.approx(1 - 1 / 16)
    assert m["identity_accuracy"] == pytest.approx(12 / 16)
    assert m["motp"] == pytest.approx(0.0, abs=1e-12)


# --- physics ------------------------------------------------------------------------------------------------------
def test_segment_distance_hand_cases() -> None:
    cases = [  # p0, p1, q0, q1, distance
        ([0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], 1.0),  # parallel, overlapping
        ([0, 0, 0], [1, 0, 0], [3, 1, 0], [4, 1, 0], np.sqrt(5.0)),  # parallel, apart: end to end
        ([-1, 0, 0], [1, 0, 0], [0, -1, 0.5], [0, 1, 0.5], 0.5),  # crossing, 0.5 apart in z
        ([0, 0, 0], [1, 0, 0], [2, 1, 0], [2, 3, 0], np.sqrt(2.0)),  # clamped on both
        ([0.5, 2, 0], [0.5, 2, 0], [0, 0, 0], [1, 0, 0], 2.0),  # a point and a segment
        ([0, 0, 0], [0, 0, 0], [0, 3, 4], [0, 3, 4], 5.0),  # two points
    ]
    p0, p1, q0, q1, expected = (np.array(c, dtype=float) for c in zip(*cases))
    np.testing.assert_allclose(segment_distance(p0, p1, q0, q1), expected, atol=1e-12)


def test_segment_distance_matches_numerical_minimum() -> None:
    p0, p1, q0, q1 = RNG.normal(size=(4, 40, 3))
    q1[:8] = q0[:8] + 1e-3 * (p1[:8] - p0[:8])  # some nearly parallel pairs
    q0[8:12] = q1[8:12]  # and some point-like ones
    exact = segment_distance(p0, p1, q0, q1)
    for i in range(len(exact)):  # squared distance is convex in (s, t): the bounded minimum is the global one
        def squared(st: np.ndarray) -> float:
            return float(np.sum((p0[i] + st[0] * (p1[i] - p0[i]) - q0[i] - st[1] * (q1[i] - q0[i])) ** 2))
        best = min((minimize(squared, x0, bounds=[(0, 1), (0, 1)], method="L-BFGS-B",
                             options={"ftol": 1e-15, "gtol": 1e-12}) for x0 in ([0.5, 0.5], [0.0, 1.0])),
                   key=lambda r: r.fun)
        assert exact[i] == pytest.approx(np.sqrt(best.fun), abs=1e-6)


def test_interpenetration_of_parallel_capsules() -> None:
    caps_a = np.zeros((3, 2, 2, 3))
    caps_a[:, 0] = [[0.0, 0.0, 1.0], [0.4, 0.0, 1.0]]  # forearm-like capsule, r = 0.1
    caps_a[:, 1] = [[0.0, 0.0, 2.0], [0.0, 0.0, 2.0]]  # sphere, r = 0.05, far from B
    caps_b = np.zeros((3, 1, 2, 3))
    caps_b[:, 0] = [[0.1, 0.15, 1.0], [0.3, 0.15, 1.0]]  # parallel, 0.15 m away, r = 0.1: 50 mm deep
    caps_b[1, 0, :, 1] = 0.5  # frame 1: 0.5 m apart, no contact
    caps_b[2] = np.nan  # frame 2: person B missing
    depth = interpenetration_depth_mm(caps_a, np.array([0.1, 0.05]), caps_b, np.array([0.1]))
    np.testing.assert_allclose(depth[:2], [50.0, 0.0], atol=1e-9)
    assert np.isnan(depth[2])


def test_interpenetration_chunks_frames_without_changing_depths(monkeypatch) -> None:
    """Long bouts go through in chunks of frames (bounded temporaries): the same depths as one pass over all."""
    import ringcap.eval.physics as plaus

    rng = np.random.default_rng(0)
    caps_a, caps_b = rng.normal(0.0, 0.3, (50, 24, 2, 3)), rng.normal(0.0, 0.3, (50, 24, 2, 3))
    caps_b[7] = np.nan  # a frame without person B
    radii = np.full(24, 0.05)
    whole = interpenetration_depth_mm(caps_a, radii, caps_b, radii)
    monkeypatch.setattr(plaus, "_PAIRS_PER_CHUNK", 24 * 24 * 3)  # 3 frames per chunk, the last one short
    np.testing.assert_array_equal(interpenetration_depth_mm(caps_a, radii, caps_b, radii), whole)
    assert np.isnan(whole[7]) and np.nanmin(whole) > 0.0


def test_floor_penetration() -> None:
    z = np.array([[-0.02, 0.10], [0.10, 0.30], [np.nan, -0.005], [np.nan, np.nan]])
    np.testing.assert_allclose(floor_penetration_mm(z), [20.0, 0.0, 5.0, np.nan], atol=1e-12)
    np.testing.assert_allclose(floor_penetration_mm(z[:, 1], floor_z_m=0.2), [100.0, 0.0, 205.0, np.nan])


def test_foot_skating_of_a_sliding_planted_foot() -> None:
    fps, speed = 30.0, 0.3  # m/s -> 10 mm per frame
    t = np.arange(12) / fps
    feet = np.zeros((12, 2, 3))
    feet[:, 0, 0] = speed * t
    feet[:, 0, 2] = 0.02  # in contact throughout
    feet[:, 1, 1] = 5.0 * t
    feet[:, 1, 2] = 0.30  # swinging in the air, fast: not counted
    assert foot_skating_mm(feet) == pytest.approx(10.0)
    assert foot_skating_mm_s(feet, fps) == pytest.approx(300.0)
    feet[6, 0] += [0.5, 0.0, 0.06]  # lifted and swung in frame 6: steps 5->6 and 6->7 drop out, the rest slide 10 mm
    feet[9, 0] = np.nan
    assert foot_skating_mm(feet) == pytest.approx(10.0)
    feet[:, 0, 0] = 0.0  # planted and still
    assert foot_skating_mm(feet) == pytest.approx(0.0)
    feet[..., 2] = 0.5
    assert np.isnan(foot_skating_mm(feet))
