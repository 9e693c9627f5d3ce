# Person detector: RTMDet exported end to end by mmdeploy (NMS inside), as rtmlib publishes it (e.g. the
# rtmdet_m_640-8xb32_coco-person end2end.onnx of Pose2Sim / rtmlib users): outputs `dets` (1, N, 5) = x0, y0, x1,
# y1, score in input px and `labels` (1, N). Any mmdet detector exported so (YOLOX-from-mmdet too) reads the same.
# Use with: snakemake --cores all --configfile config/models/rtmdet.yaml (merged over config/config.yaml; give a
# detector and a pose file together to change both).
# ringcap does not ship or download these weights: set `model` to your file.
tracking:
  detector:
    model: models/rtmdet_m_640-8xb32_coco-person.onnx
    family: rtmdet
    person_class: 0         # the label of persons (0 in COCO, and the only label of a person-only model)
    input_hw: [640, 640]    # read from the graph when static
    # Family defaults, written out: mmdet's data preprocessor (bgr_to_rgb false): BGR, mean/std in BGR order,
    # letterbox at the top-left (mmdet's Pad).
    channel_order: bgr
    mean: [103.53, 116.28, 123.675]
    std: [57.375, 57.12, 58.395]
    letterbox_center: false
    score_threshold: 0.3
