"""The model families users bring, each as an ONNX graph built here with the family's exact input/output
signature and outputs computable by hand (constant boxes whose score is an input pixel; a pose "model" that finds
the brightest column and row of its crop), run through the detector / estimator and the stage doors; golden
decoding against rtmlib's ``get_simcc_maximum`` and mmpose's ``refine_keypoints_dark``; clear errors."""

from itertools import product
from pathlib import Path

import cv2
import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper, numpy_helper

from ringcap.detect import Detector, DetectorSettings
from ringcap.errors import ConfigError, StageError
from ringcap.joints import COCO17_FLIP
from ringcap.pose2d import PoseEstimator, PoseSettings
from ringcap.pose2d.crop import box_center_scale
from ringcap.pose2d.decode import decode_heatmaps, heatmap_maximum
from ringcap.pose2d.simcc import decode_simcc, flip_back_simcc, simcc_maximum

REPO = Path(__file__).resolve().parents[1]


# ----------------------------------------------------------------------------------------------- graph building
def _save(path, nodes, inputs, outputs, inits):
    graph = helper.make_graph(nodes, "g", inputs, outputs,
                              [numpy_helper.from_array(np.asarray(v), k) for k, v in inits.items()])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], ir_version=10)
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    return str(path)


def _image_input(name, hw, layout, batch=1):
    shape = [batch, 3, *hw] if layout == "nchw" else [batch, *hw, 3]
    nodes = [] if layout == "nchw" else [helper.make_node("Transpose", [name], ["x"], perm=[0, 3, 1, 2])]
    if layout == "nchw":
        nodes.append(helper.make_node("Identity", [name], ["x"]))
    return helper.make_tensor_value_info(name, TensorProto.FLOAT, shape), nodes


def detector_graph(path, outputs, hw=(160, 160), layout="nchw", gain=1.0):
    """A detector whose outputs are constants ``base`` plus ``mask`` x (``gain`` x the input's channel 0 at the
    input's centre pixel): ``outputs`` maps name -> (base, mask) (mask None: the constant alone)."""
    inp, nodes = _image_input("images", hw, layout)
    H, W = hw
    inits = {"starts": np.array([0, 0, H // 2, W // 2], np.int64),
             "ends": np.array([1, 1, H // 2 + 1, W // 2 + 1], np.int64), "gain": np.array(gain, np.float32),
             "one": np.array([1, 1, 1], np.int64)}
    nodes += [helper.make_node("Slice", ["x", "starts", "ends"], ["pixel"]),
              helper.make_node("Mul", ["pixel", "gain"], ["scaled"]),
              helper.make_node("Reshape", ["scaled", "one"], ["score"])]
    outs = []
    for name, (base, mask) in outputs.items():
        inits[f"{name}_base"] = base
        if mask is None:
            nodes.append(helper.make_node("Identity", [f"{name}_base"], [name]))
        else:
            inits[f"{name}_mask"] = mask.astype(np.float32)
            nodes += [helper.make_node("Mul", [f"{name}_mask", "score"], [f"{name}_s"]),
                      helper.make_node("Add", [f"{name}_base", f"{name}_s"], [name])]
        dtype = TensorProto.INT64 if base.dtype == np.int64 else TensorProto.FLOAT
        outs.append(helper.make_tensor_value_info(name, dtype, list(base.shape)))
    return _save(path, nodes, [inp], outs, inits)


def _frame(bgr, hw=(200, 300)):
    return np.full((*hw, 3), bgr, np.uint8)


# Frames of 200 x 300 (h x w) into a 160 x 160 input: r = 160 / 300, the image 107 px high, centred 26 px down.
R = 160 / 300
PAD_CENTRED = (160 - 107) // 2


def _to_frame(box_input, pad_y=0.0):
    return (np.asarray(box_input, np.float64) - [0, pad_y, 0, pad_y]) / R


def test_yolov8_export_decodes_person_boxes_through_its_centred_rgb_letterbox(tmp_path):
    n, c = 50, 3  # (1, 4 + C, N): anchors last
    base = np.zeros((1, 4 + c, n), np.float32)
    mask = np.zeros_like(base)
    base[0, :4, 0] = [80, 70, 40, 60]  # cx, cy, w, h input px; its person score is the input's R / 255
    mask[0, 4, 0] = 1
    base[0, :4, 1] = [30, 60, 20, 30]
    base[0, 4:, 1] = [0.1, 0.9, 0.0]  # class 1 at 0.9, person below the threshold
    path = detector_graph(tmp_path / "yolov8n.onnx", {"output0": (base, mask)})
    det = Detector(DetectorSettings(model=path, threads=1, min_box_px=0))
    assert det.family == "yolov8" and det.input_hw == (160, 160)
    assert det.prep.channel_order == "rgb" and det.prep.letterbox_center and det.prep.std == (255.0,) * 3
    boxes, scores = det.detect(_frame((20, 100, 200)))  # BGR: R = 200
    np.testing.assert_allclose(scores, [200 / 255], rtol=1e-5)
    np.testing.assert_allclose(boxes, [_to_frame([60, 40, 100, 100], PAD_CENTRED)], atol=1e-3)
    boxes, scores = Detector(DetectorSettings(model=path, threads=1, person_class=1, min_box_px=0)).detect(
        _frame((20, 100, 200)))
    np.testing.assert_allclose(scores, [0.9], rtol=1e-6)
    np.testing.assert_allclose(boxes, [_to_frame([20, 45, 40, 75], PAD_CENTRED)], atol=1e-3)
    # The config's channel order and normalisation win over the family's: BGR / 255 reads B = 20 (below 0.3).
    assert len(Detector(DetectorSettings(model=path, threads=1, channel_order="bgr")).detect(
        _frame((20, 100, 200)))[0]) == 0


@pytest.mark.parametrize("layout", ["nchw", "nhwc"])
def test_rtmdet_mmdeploy_export_keeps_the_person_label_with_mmdet_normalisation(tmp_path, layout):
    dets = np.zeros((1, 4, 5), np.float32)
    mask = np.zeros_like(dets)
    dets[0, 0, :4] = [50, 40, 110, 100]  # x0, y0, x1, y1 input px; score = (B - 103.53) / 57.375
    mask[0, 0, 4] = 1
    dets[0, 1] = [10, 10, 40, 60, 0.95]  # label 2: not a person
    dets[0, 2] = [120, 20, 150, 90, 0.1]  # a person below the threshold
    dets[0, 3] = [51, 41, 111, 101, 0.5]  # a duplicate of the first: NMS drops it
    labels = np.array([[0, 2, 0, 0]], np.int64)
    path = detector_graph(tmp_path / f"rtmdet_{layout}.onnx", {"dets": (dets, mask), "labels": (labels, None)},
                          layout=layout)
    det = Detector(DetectorSettings(model=path, threads=1))
    assert det.family == "rtmdet" and det.io.layout == layout and det.input_hw == (160, 160)
    assert det.prep.channel_order == "bgr" and not det.prep.letterbox_center
    boxes, scores = det.detect(_frame((140, 100, 60)))
    np.testing.assert_allclose(scores, [(140 - 103.53) / 57.375], rtol=1e-4)
    np.testing.assert_allclose(boxes, [_to_frame([50, 40, 110, 100])], atol=1e-3)
    boxes, _ = Detector(DetectorSettings(model=path, threads=1, person_class=2)).detect(_frame((140, 100, 60)))
    np.testing.assert_allclose(boxes, [_to_frame([10, 10, 40, 60])], atol=1e-3)


def _yolox_raw(n_classes=2):
    # strides 8, 16, 32 on a 64 x 64 input: 64 + 16 + 4 = 84 cells; stride-16 cell (x 1, y 2) is row 64 + 2 * 4 + 1
    raw = np.zeros((1, 84, 5 + n_classes), np.float32)
    mask = np.zeros_like(raw)
    raw[0, 73, :4] = [0.5, 0.5, np.log(2.0), np.log(3.0)]  # -> cx 24, cy 40, w 32, h 48 input px
    raw[0, 73, 5] = 1.0
    mask[0, 73, 4] = 1  # objectness = the input's B / 255
    raw[0, 10, :] = [0, 0, 0, 0, 0.9, 0.0, 1.0]  # class 1 only
    return raw, mask


def test_yolox_official_raw_export_with_three_strides_and_its_decoded_variant(tmp_path):
    raw, mask = _yolox_raw()
    path = detector_graph(tmp_path / "yolox_s.onnx", {"output": (raw, mask)}, hw=(64, 64), gain=1 / 255)
    frame = _frame((200, 50, 50), (120, 160))  # r = 0.4, top-left
    det = Detector(DetectorSettings(model=path, threads=1, strides=(8, 16, 32), min_box_px=0))
    assert det.family == "yolox" and det.prep.channel_order == "bgr" and det._inv_std is None
    boxes, scores = det.detect(frame)
    np.testing.assert_allclose(scores, [200 / 255], rtol=1e-5)
    clipped = [20, 40, 100, 120]  # (8, 16, 40, 64) / 0.4, its bottom clipped to the 120 px frame
    np.testing.assert_allclose(boxes, [clipped], atol=1e-3)
    # The anchors tell the strides the file was exported with: the wrong ones fail when it loads.
    with pytest.raises(StageError, match=r"yolox_s\.onnx' has 84 anchor cells; strides \[8\] .* give 64 "
                                         r"\(strides \[8, 16, 32\] fit"):
        Detector(DetectorSettings(model=path, threads=1))
    # Decoded in the graph (decode_in_inference): rows in input px.
    decoded = np.zeros((1, 30, 6), np.float32)
    dmask = np.zeros_like(decoded)
    decoded[0, 3] = [24, 40, 32, 48, 0, 1.0]
    dmask[0, 3, 4] = 1
    dpath = detector_graph(tmp_path / "yolox_decoded.onnx", {"output": (decoded, dmask)}, hw=(64, 64), gain=1 / 255)
    boxes, scores = Detector(DetectorSettings(model=dpath, family="yolox", decoded=True, threads=1,
                                              min_box_px=0)).detect(frame)
    np.testing.assert_allclose(boxes, [clipped], atol=1e-3)


def test_an_unknown_detector_signature_names_the_file_its_outputs_and_the_layouts_read(tmp_path):
    path = detector_graph(tmp_path / "mystery.onnx", {"boxes": (np.zeros((1, 4, 4), np.float32), None),
                                                      "scores": (np.zeros((1, 4), np.float32), None)})
    with pytest.raises(StageError) as err:
        Detector(DetectorSettings(model=path, threads=1))
    text = str(err.value)
    assert "mystery.onnx' has outputs boxes (1, 4, 4), scores (1, 4): not a known detector layout" in text
    assert "yolox: one output (1, N, 5 + C)" in text and "rtmdet: 'dets' (1, N, 5)" in text
    assert "yolov8: one output (1, 4 + C, N)" in text and "tracking.detector.family" in text
    # A family named in the config is checked against the graph too.
    base = np.zeros((1, 50, 7), np.float32)
    path = detector_graph(tmp_path / "yolox_like.onnx", {"output": (base, None)})
    with pytest.raises(StageError, match=r"outputs output \(1, 50, 7\): not the yolov8 layout"):
        Detector(DetectorSettings(model=path, family="yolov8", threads=1))
    with pytest.raises(ConfigError, match="family"):
        DetectorSettings(family="detr")


# ----------------------------------------------------------------------------------------------- pose graphs
def pose_graph(path, family, hw=(256, 192), layout="nchw", gain=0.2, y_first=False, k=17):
    """A pose model that finds the brightest spot of channel 0 of its crop, for every one of ``k`` keypoints.

    simcc: ``simcc_x`` = gain x the column maxima, each repeated twice (split ratio 2), ``simcc_y`` the row
    maxima likewise: the argmax / 2 is the spot's column / row in input px. heatmap: gain x (channel 0 + 2.2)
    max-pooled 4 x 4: the spot's cell in a (h / 4, w / 4) map."""
    inp, nodes = _image_input("input", hw, layout, batch="batch")
    H, W = hw
    inits = {"c0": np.array([0], np.int64), "c1": np.array([1], np.int64), "ax1": np.array([1], np.int64),
             "gain": np.array(gain, np.float32), "expand": np.array([1, k, 1] if family == "simcc" else
                                                                    [1, k, 1, 1], np.int64),
             "flat": np.array([0, 1, -1], np.int64), "shift": np.array(2.2, np.float32)}
    nodes.append(helper.make_node("Slice", ["x", "c0", "c1", "ax1"], ["ch"]))  # (B, 1, H, W)
    if family == "simcc":
        outs = []
        for name, axis, size in (("simcc_x", 2, W), ("simcc_y", 3, H)):
            nodes += [helper.make_node("ReduceMax", ["ch"], [f"{name}_m"], axes=[axis], keepdims=0),  # (B, 1, n)
                      helper.make_node("Unsqueeze", [f"{name}_m", "minus1"], [f"{name}_u"]),
                      helper.make_node("Concat", [f"{name}_u", f"{name}_u"], [f"{name}_2"], axis=-1),
                      helper.make_node("Reshape", [f"{name}_2", "flat"], [f"{name}_r"]),  # (B, 1, 2 n)
                      helper.make_node("Expand", [f"{name}_r", "expand"], [f"{name}_e"]),
                      helper.make_node("Mul", [f"{name}_e", "gain"], [name])]
            outs.append(helper.make_tensor_value_info(name, TensorProto.FLOAT, ["batch", k, 2 * size]))
        inits["minus1"] = np.array([-1], np.int64)
        outs = outs[::-1] if y_first else outs
    else:
        nodes += [helper.make_node("Add", ["ch", "shift"], ["pos"]),
                  helper.make_node("MaxPool", ["pos"], ["pooled"], kernel_shape=[4, 4], strides=[4, 4]),
                  helper.make_node("Expand", ["pooled", "expand"], ["pe"]),
                  helper.make_node("Mul", ["pe", "gain"], ["heatmaps"])]
        outs = [helper.make_tensor_value_info("heatmaps", TensorProto.FLOAT, ["batch", k, H // 4, W // 4])]
    return _save(path, nodes, [inp], outs, inits)


def _box_at_unit_scale(cx, cy, hw=(256, 192), padding=1.25):
    """The box whose padded crop maps frame px to input px 1:1 (scale = the input size), centred at (cx, cy)."""
    hw_box = np.array(hw[::-1]) / padding / 2
    return np.array([[cx - hw_box[0], cy - hw_box[1], cx + hw_box[0], cy + hw_box[1]]])


WHITE_NORM = (255 - 123.675) / 58.395  # the R channel of a white pixel after ImageNet normalisation


@pytest.mark.parametrize("layout", ["nchw", "nhwc"])
def test_rtmpose_simcc_export_finds_the_spot_in_frame_px(tmp_path, layout):
    path = pose_graph(tmp_path / f"rtmpose_{layout}.onnx", "simcc", layout=layout)
    est = PoseEstimator(PoseSettings(model=path, threads=1))
    assert est.family == "simcc" and est.io.layout == layout and est.input_hw == (256, 192)
    frame = np.zeros((300, 400, 3), np.uint8)
    frame[120, 150] = (0, 0, 255)  # one red pixel (BGR)
    boxes = np.concatenate([_box_at_unit_scale(140, 130), _box_at_unit_scale(170, 100)])
    center, scale = box_center_scale(boxes, est.input_hw)
    np.testing.assert_allclose(scale, [[192, 256]] * 2)
    xy, conf = est.estimate(*est.crops_of(frame, boxes))
    np.testing.assert_allclose(xy, np.broadcast_to([150, 120], (2, 17, 2)), atol=1e-4)
    np.testing.assert_allclose(conf, 0.2 * WHITE_NORM, rtol=1e-5)  # min of the two maxima (equal here)
    # Flip test: the mirrored crop's vectors flipped back land on the same spot.
    xy_flip, _ = PoseEstimator(PoseSettings(model=path, threads=1, flip_test=True)).estimate(
        *est.crops_of(frame, boxes))
    assert np.abs(xy_flip - 150.0)[..., 0].max() <= 0.5 + 1e-6 and np.allclose(xy_flip[..., 1], 120)
    # Channel order: read as BGR, channel 0 is the (empty) blue plane; every score <= 0, so no keypoint.
    bgr = PoseEstimator(PoseSettings(model=path, threads=1, channel_order="bgr"))
    _, conf = bgr.estimate(*bgr.crops_of(frame, boxes))
    assert (conf == 0).all()


def test_simcc_outputs_found_by_name_in_any_order_and_split_ratio_checked(tmp_path):
    path = pose_graph(tmp_path / "y_first.onnx", "simcc", y_first=True)  # simcc_y declared before simcc_x
    est = PoseEstimator(PoseSettings(model=path, threads=1))
    assert [name for name, _ in est.io.outputs] == ["simcc_y", "simcc_x"]
    frame = np.zeros((300, 400, 3), np.uint8)
    frame[120, 150] = 255
    xy, _ = est.estimate(*est.crops_of(frame, _box_at_unit_scale(140, 130)))
    np.testing.assert_allclose(xy[0], np.broadcast_to([150, 120], (17, 2)), atol=1e-4)
    with pytest.raises(StageError, match=r"y_first\.onnx': simcc_x has 384 bins for an input 192 px wide/high, "
                                         r"not 192 x simcc_split_ratio 3\.0 \(set pose2d.simcc_split_ratio to 2\)"):
        PoseEstimator(PoseSettings(model=path, threads=1, simcc_split_ratio=3.0))


def test_heatmap_export_in_nhwc_decodes_the_spot_cell_and_halpe26_keeps_the_coco_keypoints(tmp_path):
    frame = np.zeros((300, 400, 3), np.uint8)
    # Crop px 4 * 27 .. 4 * 27 + 3 (x) and 4 * 30 .. + 3 (y) of the unit-scale box at (140, 130): heatmap cell
    # (27, 30), which mmpose's convention maps back to input px (108, 120), frame px (140 - 96 + 108, 130 - 128 + 120).
    x0, y0 = 140 - 96 + 108, 130 - 128 + 120
    frame[y0:y0 + 4, x0:x0 + 4] = 255
    for k, layout in ((17, "nhwc"), (26, "nchw")):
        path = pose_graph(tmp_path / f"hm_{k}_{layout}.onnx", "heatmap", layout=layout, k=k)
        est = PoseEstimator(PoseSettings(model=path, threads=1))
        assert est.family == "heatmap" and est.io.layout == layout
        xy, conf = est.estimate(*est.crops_of(frame, _box_at_unit_scale(140, 130)))
        assert xy.shape == (1, 17, 2)
        np.testing.assert_allclose(xy[0], np.broadcast_to([x0, y0], (17, 2)), atol=1e-6)  # DARK: symmetric, no step
        np.testing.assert_allclose(conf, 0.2 * (WHITE_NORM + 2.2), rtol=1e-5)


def test_an_unknown_pose_signature_names_the_file_its_outputs_and_the_layouts_read(tmp_path):
    inp, nodes = _image_input("input", (256, 192), "nchw")
    nodes.append(helper.make_node("ReduceMean", ["x"], ["vector"], axes=[2], keepdims=0))  # (1, 3, 192)
    path = _save(tmp_path / "odd_pose.onnx", nodes, [inp],
                 [helper.make_tensor_value_info("vector", TensorProto.FLOAT, [1, 3, 192])], {})
    with pytest.raises(StageError) as err:
        PoseEstimator(PoseSettings(model=path, threads=1))
    text = str(err.value)
    assert "odd_pose.onnx' has outputs vector (1, 3, 192): not a known pose layout" in text
    assert "heatmap: one output (B, K, h, w)" in text and "simcc: 'simcc_x' (B, K, Wx) and 'simcc_y'" in text
    assert "pose2d.family" in text
    with pytest.raises(StageError, match=r"not the simcc layout"):
        PoseEstimator(PoseSettings(model=pose_graph(tmp_path / "hm.onnx", "heatmap"), family="simcc", threads=1))
    # An input that is no image batch.
    flat = helper.make_tensor_value_info("input", TensorProto.FLOAT, [1, 100])
    path = _save(tmp_path / "flat.onnx", [helper.make_node("Identity", ["input"], ["out"])], [flat],
                 [helper.make_tensor_value_info("out", TensorProto.FLOAT, [1, 100])], {})
    with pytest.raises(StageError, match=r"flat\.onnx': input 'input' has shape \[1, 100\]; ringcap reads an image "
                                         r"batch \(B, 3, H, W\) \(NCHW\) or \(B, H, W, 3\) \(NHWC\)"):
        PoseEstimator(PoseSettings(model=path, threads=1))


# ----------------------------------------------------------------------------------------------- golden decoding
def rtmlib_get_simcc_maximum(simcc_x, simcc_y):
    """rtmlib's ``get_simcc_maximum`` (rtmlib/tools/pose_estimation/post_processings.py), as published."""
    N, K, Wx = simcc_x.shape
    simcc_x = simcc_x.reshape(N * K, -1)
    simcc_y = simcc_y.reshape(N * K, -1)
    x_locs = np.argmax(simcc_x, axis=1)
    y_locs = np.argmax(simcc_y, axis=1)
    locs = np.stack((x_locs, y_locs), axis=-1).astype(np.float32)
    max_val_x = np.amax(simcc_x, axis=1)
    max_val_y = np.amax(simcc_y, axis=1)
    mask = max_val_x > max_val_y
    max_val_x[mask] = max_val_y[mask]
    vals = max_val_x
    locs[vals <= 0.] = -1
    return locs.reshape(N, K, 2), vals.reshape(N, K)


def rtmlib_postprocess(simcc_x, simcc_y, input_wh, center, scale, simcc_split_ratio=2.0):
    """rtmlib's ``RTMPose.postprocess`` for one box: bins -> input px -> frame px."""
    locs, scores = rtmlib_get_simcc_maximum(simcc_x, simcc_y)
    keypoints = locs / simcc_split_ratio
    keypoints = keypoints / np.asarray(input_wh) * scale
    keypoints = keypoints + center - scale / 2
    return keypoints, scores


def test_simcc_decoding_matches_rtmlib():
    from ringcap.pose2d.crop import heatmap_to_frame

    rng = np.random.default_rng(7)
    sx = rng.normal(0.2, 0.3, (5, 17, 384)).astype(np.float32)
    sy = rng.normal(0.2, 0.3, (5, 17, 512)).astype(np.float32)
    sx[0, 3] -= 5.0  # a keypoint whose x maxima is <= 0: location -1, score <= 0
    locs, vals = simcc_maximum(sx, sy)
    ref_locs, ref_vals = rtmlib_get_simcc_maximum(sx.copy(), sy.copy())
    np.testing.assert_array_equal(locs, ref_locs)
    np.testing.assert_array_equal(vals, ref_vals)
    assert (locs[0, 3] == -1).all()
    _, mean = simcc_maximum(sx, sy, "mean")
    np.testing.assert_allclose(mean, 0.5 * (sx.max(-1) + sy.max(-1)))
    center = rng.uniform(100, 500, (5, 2))
    scale = rng.uniform(100, 300, (5, 2))
    kp, conf = decode_simcc(sx, sy, 2.0)
    xy = heatmap_to_frame(kp, center, scale, (256, 192))
    for i in range(5):
        ref_xy, ref_s = rtmlib_postprocess(sx[i:i + 1].copy(), sy[i:i + 1].copy(), (192, 256), center[i], scale[i])
        np.testing.assert_allclose(xy[i], ref_xy[0], rtol=1e-6, atol=1e-4)
        np.testing.assert_allclose(conf[i], np.clip(ref_s[0], 0, 1))
    # Flip back: mmpose's flip_vectors (x reversed, left/right swapped).
    fx, fy = flip_back_simcc(sx, sy, COCO17_FLIP)
    np.testing.assert_array_equal(fx, sx[:, list(COCO17_FLIP)][..., ::-1])
    np.testing.assert_array_equal(fy, sy[:, list(COCO17_FLIP)])


def mmpose_gaussian_blur(heatmaps, kernel=11):
    """mmpose's ``gaussian_blur`` (mmpose/codecs/utils/post_processing.py): zero-padded, rescaled to the max."""
    border = (kernel - 1) // 2
    K, H, W = heatmaps.shape
    heatmaps = heatmaps.copy()
    for k in range(K):
        origin_max = np.max(heatmaps[k])
        dr = np.zeros((H + 2 * border, W + 2 * border), dtype=np.float32)
        dr[border:-border, border:-border] = heatmaps[k].copy()
        dr = cv2.GaussianBlur(dr, (kernel, kernel), 0)
        heatmaps[k] = dr[border:-border, border:-border].copy()
        heatmaps[k] *= origin_max / np.max(heatmaps[k])
    return heatmaps


def mmpose_refine_keypoints_dark(keypoints, heatmaps, blur_kernel_size):
    """mmpose's ``refine_keypoints_dark`` (mmpose/codecs/utils/refinement.py), keypoints (N, K, 2), maps (K, H, W)."""
    N, K = keypoints.shape[:2]
    H, W = heatmaps.shape[1:]
    heatmaps = mmpose_gaussian_blur(heatmaps, blur_kernel_size)
    np.maximum(heatmaps, 1e-10, out=heatmaps)
    np.log(heatmaps, out=heatmaps)
    for n, k in product(range(N), range(K)):
        x, y = keypoints[n, k, :2].astype(int)
        if 1 < x < W - 2 and 1 < y < H - 2:
            dx = 0.5 * (heatmaps[k, y, x + 1] - heatmaps[k, y, x - 1])
            dy = 0.5 * (heatmaps[k, y + 1, x] - heatmaps[k, y - 1, x])
            dxx = 0.25 * (heatmaps[k, y, x + 2] - 2 * heatmaps[k, y, x] + heatmaps[k, y, x - 2])
            dxy = 0.25 * (heatmaps[k, y + 1, x + 1] - heatmaps[k, y - 1, x + 1] - heatmaps[k, y + 1, x - 1]
                          + heatmaps[k, y - 1, x - 1])
            dyy = 0.25 * (heatmaps[k, y + 2, x] - 2 * heatmaps[k, y, x] + heatmaps[k, y - 2, x])
            derivative = np.array([[dx], [dy]])
            hessian = np.array([[dxx, dxy], [dxy, dyy]])
            if dxx * dyy - dxy ** 2 != 0:
                offset = -np.linalg.inv(hessian) @ derivative
                keypoints[n, k, :2] += np.squeeze(np.array(offset.T), axis=0)
    return keypoints


def test_dark_decoding_matches_mmpose_on_noisy_two_mode_maps_and_near_edges():
    rng = np.random.default_rng(3)
    ys, xs = np.mgrid[0:64, 0:48]
    truth = np.concatenate([rng.uniform([4, 4], [44, 60], (15, 2)), [[2.3, 30.0], [46.0, 1.6]]])  # two at edges
    maps = []
    for t in truth:
        sx, sy = rng.uniform(1.5, 3.5, 2)
        m = np.exp(-((xs - t[0]) ** 2 / (2 * sx ** 2) + (ys - t[1]) ** 2 / (2 * sy ** 2)))
        m += 0.3 * np.exp(-((xs - t[0] - 5) ** 2 + (ys - t[1] + 4) ** 2) / 8)  # a second, weaker mode
        maps.append(m + rng.normal(0, 0.02, m.shape))
    heat = np.stack(maps)[None].astype(np.float32)
    ours, _ = decode_heatmaps(heat, "dark")
    locs, _ = heatmap_maximum(heat)
    reference = mmpose_refine_keypoints_dark(locs.copy(), heat[0], 11)
    np.testing.assert_allclose(ours, reference, atol=1e-4)
    assert np.abs(ours - locs).max() > 0.05  # the refinement did move the maxima


# ----------------------------------------------------------------------------------------------- config and stage
def _example(name):
    import yaml

    from ringcap.io.sheet import load_schema, validate_config

    config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    example = yaml.safe_load((REPO / "config" / "models" / name).read_text())
    for section, values in example.items():  # as Snakemake merges --configfile over config.yaml
        for key, value in values.items():
            config.setdefault(section, {})[key] = value
    validate_config(config, load_schema(REPO / "workflow" / "schemas" / "config.schema.yaml"))
    return example


def _family_graph(tmp_path, family, hw):
    H, W = hw
    if family == "yolox":
        n = sum((H // s) * (W // s) for s in (8, 16, 32))
        return detector_graph(tmp_path / "yolox.onnx", {"output": (np.zeros((1, n, 85), np.float32), None)}, hw)
    if family == "yolov8":
        return detector_graph(tmp_path / "v8.onnx", {"output0": (np.zeros((1, 84, 8400), np.float32), None)}, hw)
    return detector_graph(tmp_path / "rtmdet.onnx", {"dets": (np.zeros((1, 100, 5), np.float32), None),
                                                     "labels": (np.zeros((1, 100), np.int64), None)}, hw)


@pytest.mark.parametrize("name", ["yolox.yaml", "rtmdet.yaml", "yolov8.yaml"])
def test_detector_config_examples_validate_and_load_their_familys_graph(tmp_path, name):
    from ringcap.settings import parse_settings
    from ringcap.track import TrackStageSettings

    example = _example(name)
    settings = parse_settings(TrackStageSettings, example["tracking"], "tracking").detector
    family = settings.family
    assert name == f"{family}.yaml"
    # Each example spells out its family's defaults: the same as leaving them to "auto".
    auto = DetectorSettings(family=family)
    assert settings.preprocessing(family) == auto.preprocessing(family)
    from dataclasses import replace

    path = _family_graph(tmp_path, family, tuple(settings.input_hw))
    det = Detector(replace(settings, model=path, threads=1))
    assert det.family == family and det.input_hw == tuple(settings.input_hw)
    assert Detector(DetectorSettings(model=path, threads=1, strides=settings.strides)).family == family  # auto
    boxes, _ = det.detect(_frame((90, 90, 90)))
    assert boxes.shape == (0, 4)  # all-zero outputs: nobody


@pytest.mark.parametrize("name, family", [("rtmpose.yaml", "simcc"), ("vitpose.yaml", "heatmap")])
def test_pose_config_examples_validate_and_load_their_familys_graph(tmp_path, name, family):
    from dataclasses import replace

    from ringcap.settings import parse_settings

    settings = parse_settings(PoseSettings, _example(name)["pose2d"], "pose2d")
    assert settings.family == family
    est = PoseEstimator(replace(settings, model=pose_graph(tmp_path / "p.onnx", family), threads=1))
    assert est.family == family and est.input_hw == tuple(settings.input_hw)
    assert PoseEstimator(PoseSettings(model=est.settings.model, threads=1)).family == family  # auto


def test_a_yolov8_detector_and_an_rtmpose_model_through_the_track_and_pose2d_stages(tmp_path):
    """The doors the workflow's adapters call: ``track_camera`` with a YOLOv8-signature detector whose box sits on
    a bright square, then ``pose_camera`` with a SimCC model that finds it, on a lossless video."""
    from ringcap.pose2d import pose_camera
    from ringcap.track import TrackStageSettings, track_camera

    video = tmp_path / "cam01.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"FFV1"), 30, (300, 200))
    spots = [(100 + 2 * i, 90) for i in range(10)]  # the square's top-left corner moves right
    for x, y in spots:
        image = np.full((200, 300, 3), (40, 60, 200), np.uint8)  # R = 200 at the input's centre pixel
        image[y:y + 3, x:x + 3] = 255
        writer.write(image)
    writer.release()
    base = np.zeros((1, 84, 100), np.float32)
    mask = np.zeros_like(base)
    base[0, :4, 0] = [60, 75, 50, 90]  # input px; frame box (r = 160 / 300, centred 26 px down)
    mask[0, 4, 0] = 1
    detector = detector_graph(tmp_path / "yolov8.onnx", {"output0": (base, mask)})
    settings = TrackStageSettings(detector=DetectorSettings(model=detector, threads=1))
    tracks, info = track_camera(video, "cam01", settings, n_persons=1, frame_offset=5, bout="b1")
    # The tracker confirms a track on its second hit or so: every later frame carries it.
    assert info["n_frames"] == 10 and set(tracks.track_id.tolist()) == {0} and len(tracks) >= 8
    np.testing.assert_array_equal(tracks.frame, np.arange(10 - len(tracks), 10))
    np.testing.assert_allclose(tracks.box, np.broadcast_to(_to_frame([35, 30, 85, 120], PAD_CENTRED),
                                                           (len(tracks), 4)), atol=0.5)
    np.testing.assert_allclose(tracks.score, 200 / 255, rtol=1e-3)
    kp = pose_camera(video, tracks, PoseSettings(model=pose_graph(tmp_path / "rtmpose.onnx", "simcc"), threads=1),
                     frame_offset=5, bout="b1")
    assert len(kp) == len(tracks) and kp.frame.min() == tracks.frame.min() + 5
    # The crop scale is 1.25 x the box height over 256 px: the square's 3 px are about 1.4 crop px wide.
    s = 256 / (1.25 * (tracks.box[0, 3] - tracks.box[0, 1]))
    spot_xy = np.array(spots, np.float64) + 1  # the square's centre pixel
    err = np.abs(kp.xy - spot_xy[kp.frame - 5][:, None]).max()
    assert err <= 1.0 + 1 / s, err
    assert (kp.confidence > 0.3).all()
