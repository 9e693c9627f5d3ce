# Real footage with the models ringcap ships for it: MediaPipe BlazePose's person detector and full-body landmark
# model (Apache-2.0, Google; trained on real people), run with LiteRT. envs/setup.sh takes them out of PyPI's
# mediapipe==0.10.14 wheel into .venv/share/ringcap/models/mediapipe/, so the names below resolve with no path.
# Use with: snakemake --cores all --configfile config/models/blazepose.yaml (merged over config/config.yaml; it
# sets the detector and the pose model together).
# The detector finds each person's region (from the face and the hips), the landmark model places 33 landmarks in
# it, and their extent is the person's box; the pose stage runs the landmark model again on each tracked box and
# keeps the 17 COCO keypoints (confidence = landmark visibility x pose presence).
tracking:
  detector:
    model: mediapipe/pose_detection.tflite
    family: blazepose
    landmark_model: mediapipe/pose_landmark_full.tflite
    score_threshold: 0.5    # detector score x pose presence
    nms_iou: 0.65           # one person's regions from two windows give boxes that overlap more than this
    min_box_px: 8.0
pose2d:
  model: mediapipe/pose_landmark_full.tflite
  family: blazepose
  input_hw: [256, 256]      # the landmark model's square crop
  padding: 1.25             # the box's long side x 1.25 (BlazePose's region scale)
  channel_order: rgb
  mean: [0, 0, 0]           # RGB / 255
  std: [255, 255, 255]
