# Person detector: an Ultralytics YOLOv8 / YOLO11 detection export (`yolo export model=yolov8m.pt format=onnx`):
# one output (1, 84, 8400) = cx, cy, w, h in input px then 80 COCO class scores, no objectness.
# Use with: snakemake --cores all --configfile config/models/yolov8.yaml (merged over config/config.yaml; give a
# detector and a pose file together to change both).
# ringcap does not ship or download these weights: set `model` to your file.
tracking:
  detector:
    model: models/yolov8m.onnx
    family: yolov8
    person_class: 0         # COCO person
    input_hw: [640, 640]    # read from the graph when static
    # Family defaults, written out: RGB / 255, letterbox centred (Ultralytics' LetterBox), padding 114.
    channel_order: rgb
    mean: [0.0, 0.0, 0.0]
    std: [255.0, 255.0, 255.0]
    letterbox_center: true
    score_threshold: 0.3
