"""2D pose: mmpose crop conventions, sub-pixel decoding, flip test, the ONNX contract (demo model and ViTPose-B)."""

import numpy as np
import pytest
import torch

from ringcap.errors import ConfigError, StageError
from ringcap.joints import COCO17_FLIP
from ringcap.training.nets import ViTPose, export_onnx
from ringcap.pose2d import PoseEstimator, PoseSettings, pose_camera, pose_metrics
from ringcap.pose2d.crop import box_center_scale, crop_affines, frame_to_heatmap, heatmap_to_frame
from ringcap.pose2d.decode import decode_heatmaps, flip_back


@pytest.fixture(scope="module")
def small_bout(tmp_path_factory):
    """A short synthetic bout at the demo resolution (2 cameras, 640x480, 20 frames, camera 2 starts 3 late)."""
    from ringcap.synth import SynthSettings, synthesize_bout

    out = tmp_path_factory.mktemp("synth") / "pose"
    synthesize_bout(SynthSettings("pose", seed=4343, seconds=23 / 30, fps=30, n_cameras=2, frame_offsets=(0, 3)),
                    out)
    return out


def test_box_center_scale_pads_and_fixes_the_aspect_like_mmpose():
    center, scale = box_center_scale(np.array([[100, 50, 140, 250], [0, 0, 300, 100]]), (256, 192), 1.25)
    np.testing.assert_allclose(center, [[120, 150], [150, 50]])
    np.testing.assert_allclose(scale[0], [250 * 0.75, 250])  # tall box: width follows height (w/h = 3/4)
    np.testing.assert_allclose(scale[1], [375, 500])  # wide box: height follows width


def test_affine_and_heatmap_mapping_agree():
    center, scale = box_center_scale(np.array([[200.0, 100.0, 260.0, 300.0]]), (256, 192))
    A = crop_affines(center, scale, (256, 192))[0]
    p = np.array([[231.7, 177.2], [205.0, 290.0]])
    u = p @ A[:, :2].T + A[:, 2]
    np.testing.assert_allclose(A @ [*center[0], 1], [96, 128])  # box centre -> crop centre
    back = heatmap_to_frame((u / 4.0)[None], center, scale, (64, 48))[0]
    np.testing.assert_allclose(back, p, atol=1e-9)
    np.testing.assert_allclose(frame_to_heatmap(p[None], center, scale, (64, 48))[0], u / 4.0, atol=1e-9)


def test_normalisation_is_imagenet_rgb_nchw():
    from ringcap.pose2d.crop import IMAGENET_MEAN_RGB, IMAGENET_STD_RGB, normalize_crops

    crops = np.zeros((2, 256, 192, 3), np.uint8)
    crops[1, 5, 7] = (10, 20, 30)  # B, G, R
    blob = normalize_crops(crops)
    assert blob.shape == (2, 3, 256, 192) and blob.dtype == np.float32 and blob.flags.c_contiguous
    np.testing.assert_allclose(blob[1, :, 5, 7], (np.array([30, 20, 10]) - IMAGENET_MEAN_RGB) / IMAGENET_STD_RGB,
                               rtol=1e-6)
    np.testing.assert_allclose(blob[0, :, 0, 0], -IMAGENET_MEAN_RGB / IMAGENET_STD_RGB, rtol=1e-6)


def _gaussian(xy, hw=(64, 48), sigma=2.0):
    ys, xs = np.mgrid[0:hw[0], 0:hw[1]]
    return np.exp(-((xs - xy[0]) ** 2 + (ys - xy[1]) ** 2) / (2 * sigma ** 2)).astype(np.float32)


def test_dark_decoding_is_sub_pixel_and_beats_the_quarter_shift():
    rng = np.random.default_rng(0)
    truth = rng.uniform([5, 5], [43, 59], (17, 2))
    heat = np.stack([_gaussian(t) for t in truth])[None]
    dark, score = decode_heatmaps(heat, "dark")
    quarter, _ = decode_heatmaps(heat, "quarter")
    argmax, _ = decode_heatmaps(heat, "argmax")
    err = lambda p: np.abs(p[0] - truth).max()  # noqa: E731
    assert err(dark) < 0.08 < err(quarter) <= 0.5
    assert err(quarter) < err(argmax) + 1e-9
    assert score.shape == (1, 17) and (score > 0.9).all()


def test_flip_back_swaps_left_and_right_and_mirrors():
    truth = np.array([[10.0 + j, 20.0] for j in range(17)])
    heat = np.stack([_gaussian(t) for t in truth])[None]
    mirrored = heat[:, COCO17_FLIP, :, ::-1]  # what a perfect model sees in the flipped crop
    back, _ = decode_heatmaps(flip_back(mirrored, COCO17_FLIP, shift=False), "dark")
    np.testing.assert_allclose(back[0], truth, atol=0.05)


class _Blob(torch.nn.Module):
    """A stand-in pose model: 17 maps at 64x48 from average-pooled input (shape contract only)."""

    def forward(self, x):
        pooled = torch.nn.functional.avg_pool2d(x.mean(dim=1, keepdim=True), 4)
        return torch.sigmoid(pooled.repeat(1, 17, 1, 1))


def test_estimator_batches_and_pads_static_batch_models(tmp_path):
    export_onnx(_Blob(), torch.zeros(4, 3, 256, 192), tmp_path / "static.onnx", "heatmaps", dynamic_batch=False)
    est = PoseEstimator(PoseSettings(model=str(tmp_path / "static.onnx"), threads=1, flip_test=True))
    frame = np.random.default_rng(1).integers(0, 255, (240, 320, 3), np.uint8)
    crops, c, s = est.crops_of(frame, np.array([[10, 10, 60, 120]] * 7, np.float32))
    xy, conf = est.estimate(crops, c, s)
    assert xy.shape == (7, 17, 2) and conf.shape == (7, 17) and np.isfinite(xy).all()
    with pytest.raises(ConfigError, match="decode"):
        PoseEstimator(PoseSettings(model=str(tmp_path / "static.onnx"), decode="soft"))


def test_wrong_output_shape_is_a_clear_error_when_the_model_loads(tmp_path):
    export_onnx(torch.nn.AvgPool2d(4), torch.zeros(1, 3, 256, 192), tmp_path / "bad.onnx", "heatmaps")
    with pytest.raises(StageError, match=r"bad\.onnx' has outputs heatmaps \(batch, 3, 64, 48\): not a known pose "
                                         r"layout\. ringcap reads heatmap: one output \(B, K, h, w\)"):
        PoseEstimator(PoseSettings(model=str(tmp_path / "bad.onnx"), threads=1))


def _gt_tracks(bout_dir, camera):
    from ringcap.io.ground_truth import KIND_KEYPOINTS2D, read_ground_truth
    from ringcap.track import Tracks
    from ringcap.track.stage import gt_boxes

    gt = read_ground_truth(bout_dir / "ground_truth" / "keypoints2d.parquet", KIND_KEYPOINTS2D)
    f, p, b = gt_boxes(gt, camera)
    ok = np.isfinite(b).all(axis=1)
    return gt, Tracks(camera, f[ok], f[ok], p[ok], b[ok].astype(np.float32), np.ones(ok.sum(), np.float32))


def test_demo_model_on_true_boxes_reaches_pck_and_puts_rows_on_the_bout_timeline(small_bout):
    gt, tracks = _gt_tracks(small_bout, "cam02")
    kp = pose_camera(small_bout / "videos" / "cam02.mp4", tracks, PoseSettings(threads=1), frame_offset=3)
    assert len(kp) == len(tracks) and kp.frame.min() == 3  # video frame 0 of cam02 is bout frame 3
    assert set(kp.track_id.tolist()) == {0, 1}
    metrics = pose_metrics(kp, gt, "cam02", frame_offset=3)
    assert metrics["matched_fraction"] == 1.0
    assert metrics["pck10"] >= 0.95 and metrics["pck05"] >= 0.85, metrics  # the targets


def test_batched_in_place_crops_match_the_per_crop_path_with_and_without_overlap(small_bout, monkeypatch):
    from ringcap.io.video import iter_frames
    from ringcap.pose2d import pose_frames
    from ringcap.track import Tracks

    _, tracks = _gt_tracks(small_bout, "cam02")
    keep = tracks.frame < 20
    # every box of frames 5..9 four times over: batches of uneven size that outgrow the buffer's first allocation
    extra = keep & (tracks.frame >= 5) & (tracks.frame < 10)
    rows = np.concatenate([np.flatnonzero(keep)] + [np.flatnonzero(extra)] * 3)
    tracks = Tracks("cam02", tracks.frame[rows], tracks.frame[rows], tracks.track_id[rows] + 10 * np.repeat(
        np.arange(4), [keep.sum()] + [extra.sum()] * 3), tracks.box[rows], tracks.score[rows])
    frames = list(iter_frames(small_bout / "videos" / "cam02.mp4", "cam02", frames=set(range(20))))
    frames[3] = (frames[3][0], None)  # a frame that did not decode keeps no rows
    settings = PoseSettings(threads=1)
    inline = pose_frames(frames, tracks, settings)
    overlapped = pose_frames(frames, tracks, settings, overlap=True)
    est = PoseEstimator(settings)
    # An open session passed in is used as it is: no second session is opened.
    with monkeypatch.context() as patch:
        patch.setattr("ringcap.pose2d.stage.PoseEstimator", None)
        reused = pose_frames(frames, tracks, settings, estimator=est)
    np.testing.assert_array_equal(reused.xy, inline.xy)
    expected = {}
    for index, image in frames:
        sel = np.flatnonzero(tracks.frame == index)
        if image is None or not len(sel):
            continue
        xy, _ = est.estimate(*est.crops_of(image, tracks.box[sel]))
        expected.update({(index, int(t)): p for t, p in zip(tracks.track_id[sel], xy)})
    assert len(inline) == len(overlapped) == len(expected) and 3 not in set(inline.frame.tolist())
    for kp in (inline, overlapped):
        for f, t, xy in zip(kp.frame, kp.track_id, kp.xy):
            np.testing.assert_allclose(xy, expected[(int(f), int(t))], atol=1e-3)


def test_a_hidden_boxers_box_gets_its_confidences_scaled(small_bout):
    """Rows without a detection (tracks score 0) keep their box and keypoints, with confidences scaled by
    ``hidden_confidence`` (0 by default: the crop shows the boxer in front)."""
    from ringcap.io.video import iter_frames
    from ringcap.pose2d import pose_frames
    from ringcap.track import Tracks

    _, tracks = _gt_tracks(small_bout, "cam02")
    keep = tracks.frame < 6
    score = np.where(tracks.track_id[keep] == 1, 0.0, 0.9).astype(np.float32)
    tracks = Tracks("cam02", tracks.frame[keep], tracks.frame[keep], tracks.track_id[keep], tracks.box[keep], score)
    frames = list(iter_frames(small_bout / "videos" / "cam02.mp4", "cam02", frames=set(range(6))))
    full = pose_frames(frames, tracks, PoseSettings(threads=1, hidden_confidence=1.0))
    hidden = pose_frames(frames, tracks, PoseSettings(threads=1))
    half = pose_frames(frames, tracks, PoseSettings(threads=1, hidden_confidence=0.5))
    one = hidden.track_id == 1
    assert one.any() and (~one).any() and (full.confidence[one] > 0).any()
    np.testing.assert_array_equal(hidden.xy, full.xy)
    assert (hidden.confidence[one] == 0).all()
    np.testing.assert_allclose(hidden.confidence[~one], full.confidence[~one])
    np.testing.assert_allclose(half.confidence[one], 0.5 * full.confidence[one], rtol=1e-6)
    # Their zero-confidence keypoints are no prediction for PCK: only person 0's poses are scored.
    gt, _ = _gt_tracks(small_bout, "cam02")
    matched = pose_metrics(full, gt, "cam02")["matched_fraction"]
    assert matched > 0 and pose_metrics(hidden, gt, "cam02")["matched_fraction"] == pytest.approx(0.5 * matched)
    with pytest.raises(ConfigError, match="hidden_confidence"):
        PoseSettings(hidden_confidence=1.5)


@pytest.mark.slow
def test_vitpose_b_architecture_exports_and_runs_through_the_contract(tmp_path):
    torch.manual_seed(0)
    model = ViTPose()  # ViTPose-B: patch 16, embed 768, depth 12, heads 12, classic deconv head
    assert sum(p.numel() for p in model.parameters()) > 85e6
    path = tmp_path / "vitpose_b_random.onnx"
    export_onnx(model, torch.zeros(1, 3, 256, 192), path, "heatmaps")
    est = PoseEstimator(PoseSettings(model=str(path), threads=2, batch_size=2))
    frame = np.random.default_rng(2).integers(0, 255, (480, 640, 3), np.uint8)
    crops, c, s = est.crops_of(frame, np.array([[100, 100, 180, 300], [300, 120, 360, 330], [0, 0, 50, 90]]))
    heat = est.run(np.ascontiguousarray(np.zeros((3, 3, 256, 192), np.float32)))
    assert heat.shape == (3, 17, 64, 48)
    xy, conf = est.estimate(crops, c, s)
    assert xy.shape == (3, 17, 2) and np.isfinite(xy).all()
    # Keypoints land inside the padded crop region of their box.
    lo, hi = c - s / 2, c + s / 2
    assert ((xy >= lo[:, None] - 1) & (xy <= hi[:, None] + 1)).all()


@pytest.mark.slow
def test_track_and_pose2d_rules_on_a_video_bout(small_bout, tmp_path):
    """The rules through Snakemake on a temporary Snakefile (the repository's common/ingest/keypoints2d rules plus
    pose2d.smk): per-camera tracks and keypoints, and the camera set's QA metrics."""
    import json
    import subprocess

    from conftest import SNAKEMAKE
    from ringcap.io.keypoints2d import read_keypoints2d
    from support import REPO, synthetic_bout_row, write_coco_keypoints_from_ground_truth, write_config, write_sheet

    # Imported keypoints beside the videos (the true 2D as COCO results): the reference of pose2d's cross-check.
    reference = write_coco_keypoints_from_ground_truth(small_bout, tmp_path / "reference")
    row = {**synthetic_bout_row(small_bout, "vid"), "source2d": "video", "frame_offsets": "cam01=0;cam02=3",
           "keypoints": ";".join(f"{c}={p}" for c, p in reference.items()), "keypoints_format": "coco17"}
    write_sheet(tmp_path / "bouts.tsv", [row])
    write_config(tmp_path / "config.yaml", tmp_path / "bouts.tsv")
    rules = REPO / "workflow" / "rules"
    (tmp_path / "Snakefile").write_text("".join(f'include: "{rules / r}"\n' for r in
                                                ("common.smk", "ingest.smk", "keypoints2d.smk", "pose2d.smk")))
    targets = ["results/track/vid/all.metrics.json", "results/pose2d/vid/all.metrics.json"]
    proc = subprocess.run([SNAKEMAKE, "--snakefile", str(tmp_path / "Snakefile"), "--directory", str(tmp_path),
                           "--configfile", str(tmp_path / "config.yaml"), "--cores", "2", *targets],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-4000:]
    track = json.loads((tmp_path / targets[0]).read_text())
    pose = json.loads((tmp_path / targets[1]).read_text())
    # The worst camera's recall is bounded by the demo detector: a boxer mostly hidden behind the other is missed.
    assert set(track["per_camera"]) == {"cam01", "cam02"} and track["idf1"] >= 0.7 and track["precision_worst"] >= 0.9
    assert pose["pck10"] >= 0.8 and 0 <= pose["pck05_worst"] <= pose["pck05"] <= 1
    # cam01 (offset 0: the reference's frames are its video frames) against the imported keypoints.
    cam01 = pose["per_camera"]["cam01"]
    # Recall is bounded by the detections (the demo detector misses a hidden boxer), and a half-hidden person's
    # visible keypoints span less than his box.
    assert 0.6 <= cam01["reference_recall50"] <= cam01["detections"] / cam01["reference_persons"], cam01
    assert cam01["reference_pck10"] >= 0.6 and "reference_recall50_worst" in pose, cam01
    kp = read_keypoints2d(tmp_path / "results" / "keypoints2d" / "vid" / "cam02.parquet")
    assert kp.frames.min() >= 3 and set(kp.track_id.tolist()) <= {0, 1}  # bout timeline, tracker ids
    assert (tmp_path / "benchmarks" / "pose2d" / "vid" / "cam02.tsv").exists()


def test_reference_metrics_score_recall_and_pck_against_imported_keypoints():
    """A bout with videos and imported keypoints: recall of the reference's persons by the tracked boxes (IoU >=
    0.5 against the extent of their confident keypoints) and PCK@0.1 of that box's diagonal."""
    from ringcap.io.keypoints2d import Keypoints2D
    from ringcap.pose2d import reference_metrics

    rng = np.random.default_rng(5)

    def person(x0, y0):
        return np.stack([rng.uniform(x0, x0 + 60, 17), rng.uniform(y0, y0 + 200, 17)], -1).astype(np.float32)

    a0, b0, a1, faint = person(100, 100), person(300, 100), person(110, 100), person(500, 50)
    conf_faint = np.zeros(17, np.float32)
    conf_faint[:3] = 0.9  # three confident keypoints: not a reference person
    ref = Keypoints2D(np.array([0, 0, 1, 1]), np.full(4, "cam01"), np.full(4, -1), np.stack([a0, b0, a1, faint]),
                      np.stack([np.full(17, 0.8, np.float32)] * 3 + [conf_faint]), np.full((4, 4), np.nan, np.float32))

    def box_of(p):
        return np.array([*p.min(0) - 5, *p.max(0) + 5], np.float32)  # a detection box a little larger

    conf0 = np.ones(17, np.float32)
    conf0[:5] = 0  # five keypoints without prediction (a hidden boxer's): misses
    pred = Keypoints2D(np.array([0, 1]), np.full(2, "cam01"), np.array([0, 0]), np.stack([a0 + 5, a1 + 60]),
                       np.stack([conf0, np.ones(17, np.float32)]), np.stack([box_of(a0), box_of(a1)]))
    m = reference_metrics(pred, ref)
    assert m["reference_persons"] == 3  # b0 missed; the faint row is no person
    assert m["reference_recall50"] == pytest.approx(2 / 3)
    assert m["reference_pck10"] == pytest.approx(12 / 51)  # a0's 12 predicted within 7 px; a1's all 60 px off
    empty = reference_metrics(pred, ref.select(np.array([3])))
    assert empty["reference_persons"] == 0 and np.isnan(empty["reference_recall50"])
