"""MediaPipe BlazePose through LiteRT (ringcap.models.blazepose, the ``blazepose`` detector and pose families): the
anchors, the detector's decoding, the region geometry, the settings' checks, named errors for wrong files, and
the shipped models on the real Pose2Sim videos (the man must be found and his keypoints placed)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from ringcap.detect import DetectorSettings, make_detector
from ringcap.errors import ConfigError, StageError
from ringcap.eval.tracking import box_iou
from ringcap.io.keypoint_json import read_openpose_dir
from ringcap.models import resolve_model_path
from ringcap.models.blazepose import (ANCHORS, BLAZEPOSE_TO_COCO17, DETECTOR_INPUT, N_BODY_LANDMARKS, BlazePoseDetector,
                                      BlazePoseLandmarks, decode_detections, region_affine, region_of,
                                      ssd_anchor_centres)
from ringcap.pose2d.estimator import PoseEstimator, PoseSettings
from support import pose2sim_main_person

REALDATA = __import__("conftest").REALDATA / "pose2sim-demo-multiperson"
DETECTOR = "mediapipe/pose_detection.tflite"
LANDMARKS = "mediapipe/pose_landmark_full.tflite"
BLAZEPOSE_POSE = dict(model=LANDMARKS, family="blazepose", input_hw=(256, 256), mean=(0.0, 0.0, 0.0),
                      std=(255.0, 255.0, 255.0))


def test_anchors_are_mediapipes_ssd_grid():
    assert ANCHORS.shape == (2254, 2)
    # stride 8: 28 x 28 cells, two anchors each, row by row; then 14 x 14 x 2; then 7 x 7 x 6 (three stride-32 layers)
    np.testing.assert_allclose(ANCHORS[:3], [[0.5 / 28, 0.5 / 28]] * 2 + [[1.5 / 28, 0.5 / 28]])
    np.testing.assert_allclose(ANCHORS[1568], [0.5 / 14, 0.5 / 14])
    np.testing.assert_allclose(ANCHORS[1568 + 392: 1568 + 392 + 6], [[0.5 / 7, 0.5 / 7]] * 6)
    np.testing.assert_allclose(ANCHORS[-1], [6.5 / 7, 6.5 / 7])
    assert len(ssd_anchor_centres(224, (8, 16))) == 28 * 28 * 2 + 14 * 14 * 2


def test_detections_decode_around_anchors_with_weighted_nms():
    raw = np.zeros((2254, 12), np.float32)
    logits = np.full(2254, -10.0, np.float32)
    a, b, far = 300, 301, 2000  # two anchors of one cell (one person), one elsewhere
    for i, shift, score in ((a, 0.0, 3.0), (b, 4.0, 1.0), (far, 0.0, 2.0)):
        raw[i, 2:4] = 40.0  # a 40 px face box
        raw[i, 4:12] = np.array([0, 60, 0, -40, 0, 10, 0, -50], np.float32) + shift  # hips below, body point above
        logits[i] = score
    # the letterbox: source px * 0.5 + (10, 20) = input px
    found = decode_detections(raw, logits, 0.5, 0.3, scale=0.5, pad=(10.0, 20.0))
    assert len(found) == 2  # a and b merged
    (s0, kp0), (s1, kp1) = found
    assert s0 == pytest.approx(1 / (1 + np.exp(-3.0)))
    p, q = 1 / (1 + np.exp(-3.0)), 1 / (1 + np.exp(-1.0))
    hip_input = ANCHORS[a] * DETECTOR_INPUT + [0.0, 60.0] + q / (p + q) * 4.0  # score-weighted mean, input px
    np.testing.assert_allclose(kp0[0], (hip_input - [10.0, 20.0]) / 0.5, atol=1e-3)
    np.testing.assert_allclose(kp1[0], (ANCHORS[far] * DETECTOR_INPUT + [0.0, 60.0] - [10.0, 20.0]) / 0.5, atol=1e-3)
    assert decode_detections(raw, np.full(2254, -5.0), 0.5, 0.3, 1.0, (0.0, 0.0)) == []


@pytest.mark.parametrize("body_dir, rotation", [((0, -1), 0.0), ((1, 0), np.pi / 2), ((-1, 0), -np.pi / 2)])
def test_region_turns_the_person_upright(body_dir, rotation):
    hip = np.array([400.0, 300.0])
    body = hip + 100.0 * np.array(body_dir, float)  # image y down: (0, -1) is up
    region = region_of(0.9, np.stack([hip, body, hip, hip]))
    assert region.rotation == pytest.approx(rotation) and region.side == pytest.approx(250.0)
    A = region_affine(region.centre, region.side, region.rotation)  # crop px -> frame px
    np.testing.assert_allclose(A @ [128, 128, 1], hip)
    np.testing.assert_allclose(A @ [128, 128 - 100 * 256 / 250, 1], body, atol=1e-9)  # straight up in the crop


def test_settings_choose_blazepose_by_suffix_and_check_its_crops():
    assert DetectorSettings(model="x/pose_detection.tflite").is_blazepose
    assert not DetectorSettings().is_blazepose and not DetectorSettings(model="a.onnx", family="yolox").is_blazepose
    assert PoseSettings(model="a.tflite").is_blazepose
    with pytest.raises(ConfigError, match="BlazePose's landmark model: set pose2d.input_hw"):
        PoseEstimator(PoseSettings(model=LANDMARKS))  # the ViTPose defaults: 256 x 192, ImageNet
    with pytest.raises(ConfigError, match="family must be"):
        PoseSettings(family="openpose")


def test_wrong_files_are_named_with_what_they_have():
    with pytest.raises(StageError, match=r"detector .*pose_landmark_full.tflite.* has input \(1, 256, 256, 3\) and "
                                         r"outputs .*\(1, 195\).*: not BlazePose's detector"):
        BlazePoseDetector(resolve_model_path(LANDMARKS))
    with pytest.raises(StageError, match=r"pose model .*pose_detection.tflite.*not BlazePose's landmark model"):
        BlazePoseLandmarks(resolve_model_path(DETECTOR))
    with pytest.raises(ConfigError, match="model 'mediapipe/nothing.tflite' not found"):
        make_detector(DetectorSettings(model="mediapipe/nothing.tflite"))


def _frame(camera: str, index: int) -> np.ndarray:
    cap = cv2.VideoCapture(str(REALDATA / "videos" / f"{camera}.mp4"))
    cap.set(cv2.CAP_PROP_POS_FRAMES, index)
    ok, frame = cap.read()
    cap.release()
    assert ok, f"{camera} frame {index} did not decode"
    return frame


def _the_man(camera: str, index: int) -> tuple[np.ndarray, np.ndarray]:
    """His OpenPose keypoints (17, 2) px and confidences (17,) in that frame (support.pose2sim_main_person)."""
    ref = read_openpose_dir(REALDATA / "pose_openpose_body25" / f"{camera}_json", camera)
    ref = ref.select(np.flatnonzero(ref.frame == index))
    (row,) = pose2sim_main_person(ref)
    return ref.xy[row], ref.confidence[row]


@pytest.mark.realdata
@pytest.mark.parametrize("camera", ["cam02", "cam04"])
def test_shipped_blazepose_finds_the_real_man_and_places_his_joints(camera):
    """Five frames of a real camera: the man's box found at IoU >= 0.5 in at least four, and his keypoints within
    0.1 of his box's diagonal of OpenPose's (the issue's PCK@0.1) for most of his joints."""
    if not (REALDATA / "videos" / f"{camera}.mp4").is_file():
        pytest.skip(f"real data absent: {REALDATA}")
    detector = make_detector(DetectorSettings(model=DETECTOR, family="blazepose", score_threshold=0.5))
    estimator = PoseEstimator(PoseSettings(**BLAZEPOSE_POSE))
    assert estimator.family == "blazepose" and estimator.input_hw == (256, 256)
    found, near = [], []
    for index in (10, 30, 50, 70, 90):
        frame = _frame(camera, index)
        xy, conf = _the_man(camera, index)
        seen = conf > 0.3
        ref_box = np.concatenate([xy[seen].min(0), xy[seen].max(0)])
        boxes, _ = detector.detect(frame)
        iou = box_iou(boxes, ref_box)[:, 0]
        found.append(iou.size > 0 and iou.max() >= 0.5)
        if not found[-1]:
            continue
        pred, score = estimator.estimate_boxes(frame, boxes[[int(np.argmax(iou))]])
        assert score.shape == (1, 17) and np.all((score >= 0) & (score <= 1))
        diagonal = float(np.hypot(*(ref_box[2:] - ref_box[:2])))
        near.append((np.linalg.norm(pred[0] - xy, axis=1) <= 0.1 * diagonal)[seen].mean())
    assert sum(found) >= 4, found
    assert np.mean(near) >= 0.6, near


@pytest.mark.realdata
def test_blazepose_through_the_track_and_pose_stages():
    """The stages as the workflow runs them with config/models/blazepose.yaml, on the first frames of a real
    camera: the man tracked under one id, keypoints for every tracked box, OpenPose's man recalled."""
    import yaml

    from ringcap.pose2d.stage import pose_camera
    from ringcap.settings import parse_settings
    from ringcap.track import TrackStageSettings, track_camera

    video, N = REALDATA / "videos" / "cam02.mp4", 10
    if not video.is_file():
        pytest.skip(f"real data absent: {REALDATA}")
    config = yaml.safe_load((Path(__file__).parents[1] / "config" / "models" / "blazepose.yaml").read_text())
    tracks, info = track_camera(video, "cam02", parse_settings(TrackStageSettings, config["tracking"], "tracking"),
                                n_frames=N, n_persons=2, fps=60.0)
    assert info["n_frames"] == N and len(tracks) >= N
    kp = pose_camera(video, tracks, parse_settings(PoseSettings, config["pose2d"], "pose2d"), n_frames=N)
    assert len(kp) == len(tracks) and np.isfinite(kp.xy).all()
    from ringcap.io.keypoints2d import Keypoints2D
    from ringcap.pose2d import reference_metrics

    man = [_the_man("cam02", f) for f in range(N)]
    ref = Keypoints2D(np.arange(N), np.full(N, "cam02"), np.full(N, -1), np.stack([m[0] for m in man]),
                      np.stack([m[1] for m in man]), np.full((N, 4), np.nan, np.float32))
    metrics = reference_metrics(kp, ref)
    assert metrics["reference_recall50"] >= 0.8 and metrics["reference_pck10"] >= 0.6, metrics
    his_ids = set()
    for f, (xy, conf) in enumerate(man):
        rows = np.flatnonzero(kp.frame == f)
        centre = xy[conf > 0.3].mean(axis=0)
        inside = [r for r in rows if np.all((kp.box[r, :2] <= centre) & (centre <= kp.box[r, 2:]))]
        if inside:  # (recall >= 0.8: he may be missed in a frame); the smallest box around his keypoints' centre
            smallest = min(inside, key=lambda r: float(np.prod(kp.box[r, 2:] - kp.box[r, :2])))
            his_ids.add(int(kp.track_id[smallest]))
    assert len(his_ids) == 1, his_ids


def test_landmark_passes_are_validated():
    with pytest.raises(ConfigError, match="landmark_passes must be 1..4, got 0"):
        PoseSettings(**BLAZEPOSE_POSE, landmark_passes=0)


@pytest.mark.realdata
def test_each_further_pass_crops_the_landmarks_own_region():
    """Pass 2 crops the region of pass 1's alignment points (hip centre, full-body point), as MediaPipe's video mode
    does: the estimator's output equals that chain run by hand, and differs from the single pass."""
    if not (REALDATA / "videos" / "cam03.mp4").is_file():
        pytest.skip(f"real data absent: {REALDATA}")
    frame = _frame("cam03", 50)
    xy, conf = _the_man("cam03", 50)
    seen = conf > 0.3
    box = np.concatenate([xy[seen].min(0), xy[seen].max(0)])[None]
    one = PoseEstimator(PoseSettings(**BLAZEPOSE_POSE, landmark_passes=1))
    two = PoseEstimator(PoseSettings(**BLAZEPOSE_POSE, landmark_passes=2))
    first, _ = one.estimate_boxes(frame, box)
    refined, score = two.estimate_boxes(frame, box)
    assert not np.allclose(first, refined, atol=0.5)
    # by hand: pass 1's landmarks (all 39, frame px) in the box's first region, then in their own region
    rgb = np.ascontiguousarray(frame[..., ::-1])
    marks, _, presence = one.blazepose.in_region(rgb, one.box_region(rgb, box[0]))
    alignment = marks[N_BODY_LANDMARKS:N_BODY_LANDMARKS + 4]
    again, visibility, presence = one.blazepose.in_region(rgb, region_of(presence, alignment))
    np.testing.assert_allclose(refined[0], again[list(BLAZEPOSE_TO_COCO17)], atol=1e-3)
    np.testing.assert_allclose(score[0], visibility[list(BLAZEPOSE_TO_COCO17)] * presence, atol=1e-5)
