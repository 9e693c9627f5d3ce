# Person detector: an official YOLOX export (Megvii's tools/export_onnx.py, e.g. yolox_m.onnx): one output
# (1, N, 85) = cx, cy, w, h, objectness, 80 COCO class scores, raw over strides 8/16/32 on a 640x640 input.
# Use with: snakemake --cores all --configfile config/models/yolox.yaml (merged over config/config.yaml; give a
# detector and a pose file together to change both).
# ringcap does not ship or download these weights: set `model` to your file.
tracking:
  detector:
    model: models/yolox_m.onnx
    family: yolox
    strides: [8, 16, 32]    # the raw export's pyramid (a mismatch fails when the model loads)
    decoded: false          # true for an export made with --decode_in_inference
    person_class: 0         # COCO person
    input_hw: [640, 640]    # read from the graph when static
    # Family defaults, written out: BGR, 0..255 (no mean/std), letterbox at the top-left. Exports made with the
    # old --legacy preprocessing read RGB / 255 with ImageNet mean/std: then set channel_order rgb,
    # mean [123.675, 116.28, 103.53], std [58.395, 57.12, 57.375].
    channel_order: bgr
    letterbox_center: false
    score_threshold: 0.3
