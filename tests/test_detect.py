"""Detection: letterbox, YOLOX grid decoding, NMS, and an exported YOLOX-layout model through the same door."""

import numpy as np
import pytest
import torch
from torch import nn

from ringcap.detect import Detector, DetectorSettings, decode_grid, letterbox, postprocess
from ringcap.errors import ConfigError, StageError
from ringcap.training.nets import export_onnx


@pytest.fixture(scope="module")
def small_bout(tmp_path_factory):
    """A short synthetic bout at the demo resolution (2 cameras, 640x480, 20 frames)."""
    from ringcap.synth import SynthSettings, synthesize_bout

    out = tmp_path_factory.mktemp("synth") / "det"
    synthesize_bout(SynthSettings("det", seed=4242, seconds=20 / 30, fps=30, n_cameras=2), out)
    return out


def test_letterbox_top_left_pads_with_114_and_keeps_aspect():
    frame = np.full((480, 640, 3), 7, np.uint8)
    boxed, r, pad = letterbox(frame, (256, 320))
    assert r == pytest.approx(0.5) and pad == (0.0, 0.0)
    assert (boxed[:240] == 7).all() and (boxed[240:] == 114).all()
    boxed, r, pad = letterbox(frame, (320, 320), center=True)
    assert pad == (0.0, 40.0) and (boxed[:40] == 114).all() and (boxed[40:280] == 7).all()


def test_decode_grid_follows_yolox_demo_postprocess():
    # strides 8 and 16 on a 32x32 input: 16 + 4 cells; cell (x=3, y=2) at stride 8 is index 2 * 4 + 3 = 11.
    raw = np.zeros((20, 6), np.float32)
    raw[11] = [0.5, 0.25, np.log(4.0), np.log(2.0), 0.9, 1.0]
    raw[16 + 3] = [0.0, 0.0, 0.0, 0.0, 0.8, 0.5]  # stride 16, cell (1, 1)
    out = decode_grid(raw, (32, 32), (8, 16))
    np.testing.assert_allclose(out[11, :4], [(3 + 0.5) * 8, (2 + 0.25) * 8, 32, 16])
    np.testing.assert_allclose(out[19, :4], [16, 16, 16, 16])
    with pytest.raises(StageError, match="strides"):
        decode_grid(raw, (32, 32), (8,))


def test_postprocess_maps_back_through_the_letterbox_and_suppresses_duplicates():
    s = DetectorSettings(score_threshold=0.3, nms_iou=0.5)
    pred = np.array([[100, 60, 40, 80, 0.9, 1.0],   # input px (cx, cy, w, h)
                     [102, 61, 40, 80, 0.8, 1.0],   # duplicate of the first
                     [200, 60, 30, 60, 0.5, 0.4],   # score 0.2: below threshold
                     [250, 100, 30, 60, 0.6, 1.0]], np.float32)
    boxes, scores = postprocess(pred, 0.5, (0.0, 10.0), (640, 480), s)
    assert len(boxes) == 2
    np.testing.assert_allclose(boxes[0], [(100 - 20) / 0.5, (60 - 10 - 40) / 0.5, (100 + 20) / 0.5,
                                          (60 - 10 + 40) / 0.5])
    np.testing.assert_allclose(scores, [0.9, 0.6], rtol=1e-6)


class YoloxLike(nn.Module):
    """YOLOX's exported head layout with random weights: 3 levels (8, 16, 32), reg 4 + sigmoid obj + 80 classes."""

    def __init__(self) -> None:
        super().__init__()
        self.stem = nn.Conv2d(3, 8, 3, 2, 1)
        self.down = nn.ModuleList([nn.Conv2d(8, 8, 3, 4, 1), nn.Conv2d(8, 8, 3, 2, 1), nn.Conv2d(8, 8, 3, 2, 1)])
        self.heads = nn.ModuleList([nn.Conv2d(8, 85, 1) for _ in range(3)])

    def forward(self, x):
        x = self.stem(x)
        outs = []
        for down, head in zip(self.down, self.heads):
            x = down(x)
            o = head(x)
            outs.append(torch.cat([o[:, :4], o[:, 4:5].sigmoid(), o[:, 5:].sigmoid()], 1).flatten(2))
        return torch.cat(outs, 2).permute(0, 2, 1)


def test_yolox_layout_export_runs_through_the_detector(tmp_path):
    torch.manual_seed(0)
    path = tmp_path / "yolox_tiny_random.onnx"
    export_onnx(YoloxLike(), torch.zeros(1, 3, 128, 160), path, "output", dynamic_batch=False)
    settings = DetectorSettings(model=str(path), strides=(8, 16, 32), score_threshold=0.0, nms_iou=0.5,
                                min_box_px=0.0, threads=1)
    det = Detector(settings)
    assert det.input_hw == (128, 160)  # read from the model
    frame = np.random.default_rng(0).integers(0, 255, (240, 320, 3), np.uint8)
    boxes, scores = det.detect(frame)
    assert len(boxes) > 0 and boxes.shape[1] == 4
    assert (boxes[:, [0, 2]] >= 0).all() and (boxes[:, [0, 2]] <= 320).all()
    assert (boxes[:, [1, 3]] >= 0).all() and (boxes[:, [1, 3]] <= 240).all()
    assert np.all(np.diff(scores) <= 1e-6)  # NMS output is sorted by score
    with pytest.raises(StageError, match="cells"):
        Detector(DetectorSettings(model=str(path), strides=(8,), threads=1)).detect(frame)


def test_shipped_demo_detector_finds_the_two_boxers(small_bout):
    from ringcap.io.video import iter_frames
    from ringcap.track.stage import gt_boxes
    from ringcap.io.ground_truth import KIND_KEYPOINTS2D, read_ground_truth
    from ringcap.eval.tracking import box_iou

    det = Detector(DetectorSettings(threads=1))
    gt = read_ground_truth(small_bout / "ground_truth" / "keypoints2d.parquet", KIND_KEYPOINTS2D)
    gf, _, gb = gt_boxes(gt, "cam01")
    hits = total = 0
    for index, image in iter_frames(small_bout / "videos" / "cam01.mp4", "cam01", frames={0, 5, 10, 15}):
        boxes, _ = det.detect(image)
        truth = gb[(gf == index) & np.isfinite(gb).all(axis=1)]
        total += len(truth)
        if len(boxes) and len(truth):
            hits += int((box_iou(truth, boxes).max(axis=1) >= 0.5).sum())
    assert total > 0 and hits / total >= 0.75


def test_bad_settings_and_missing_model_fail_clearly(tmp_path):
    with pytest.raises(ConfigError, match="channel_order"):
        Detector(DetectorSettings(channel_order="bgra"))
    with pytest.raises(ConfigError, match="not found"):
        Detector(DetectorSettings(model=str(tmp_path / "nope.onnx")))
    (tmp_path / "junk.onnx").write_bytes(b"not a model")
    with pytest.raises(StageError, match="cannot load ONNX model"):
        Detector(DetectorSettings(model=str(tmp_path / "junk.onnx")))


def test_training_draws_overlapping_boxers_more_often():
    from ringcap.training.train_detector import overlap_weights
    apart = np.array([[0, 0, 10, 30], [50, 0, 60, 30]], np.float32)
    hidden = np.array([[0, 0, 10, 30], [2, 1, 11, 29]], np.float32)  # IoU ~0.7: one behind the other
    alone = np.array([[0, 0, 10, 30]], np.float32)
    p = overlap_weights([apart, hidden, alone, np.zeros((0, 4), np.float32)], 3.0)
    assert p.sum() == pytest.approx(1.0)
    assert p[1] == pytest.approx(3 * p[0]) and p[0] == p[2] == p[3]
    np.testing.assert_allclose(overlap_weights([apart, hidden], 1.0), [0.5, 0.5])
