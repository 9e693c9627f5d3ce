# Real footage with the models ringcap ships for it: MediaPipe BlazePose's person detector and full-body landmark
# models (Apache-2.0, Google; trained on real people), run with LiteRT. envs/install_models.py takes them out of
# PyPI's mediapipe==0.10.14 wheel and npm's @mediapipe/pose (the heavy landmark model) into
# .venv/share/ringcap/models/mediapipe/, so the names below resolve with no path.
# Use with: snakemake --cores all --configfile config/models/blazepose.yaml (merged over config/config.yaml; it
# sets the detector and the pose model together).
# The detector finds each person's region (from the face and the hips), the landmark model places 33 landmarks in
# it, and their extent is the person's box (the full model: one run per region on whole frames); the pose stage runs
# the heavy landmark model on each tracked box and keeps the 17 COCO keypoints (confidence = landmark visibility x
# pose presence). heavy and 3 passes were chosen by their PCK on synthetic bouts
# (tests/benchmarks/bench_blazepose_synthetic.py), not by the real test footage.
tracking:
  detector:
    model: mediapipe/pose_detection.tflite
    family: blazepose
    landmark_model: mediapipe/pose_landmark_full.tflite
    score_threshold: 0.5    # detector score x pose presence
    nms_iou: 0.65           # one person's regions from two windows give boxes that overlap more than this
    min_box_px: 8.0
pose2d:
  model: mediapipe/pose_landmark_heavy.tflite   # the most accurate of MediaPipe's three (lite, full, heavy)
  family: blazepose
  landmark_passes: 3        # the detector's region, then twice the region of the landmarks' own alignment points
                            # (heavy x 3 is 6x the CPU of pose_landmark_full.tflite x 1: README, real footage)
  input_hw: [256, 256]      # the landmark model's square crop
  padding: 1.25             # the box's long side x 1.25 (BlazePose's region scale)
  channel_order: rgb
  mean: [0, 0, 0]           # RGB / 255
  std: [255, 255, 255]
