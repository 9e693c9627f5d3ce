# 2D pose: RTMPose exported by mmdeploy, as rtmlib and Pose2Sim keep it on disk (e.g. the
# rtmpose-m_simcc-body7_pt-body7_420e-256x192 end2end.onnx): input (1, 3, 256, 192), outputs
# `simcc_x` (1, 17, 384) and `simcc_y` (1, 17, 512) (split ratio 2). Halpe-26 (body_with_feet) and
# COCO-WholeBody (133) models load too: their first 17 keypoints are COCO's.
# Use with: snakemake --cores all --configfile config/models/rtmpose.yaml (merged over config/config.yaml; give a
# detector and a pose file together to change both).
# ringcap does not ship or download these weights: set `model` to your file.
pose2d:
  model: models/rtmpose-m_simcc-body7_pt-body7_420e-256x192.onnx
  family: simcc
  input_hw: [256, 192]      # h x w, read from the graph when static
  padding: 1.25             # rtmlib's bbox_xyxy2cs
  simcc_split_ratio: 2.0    # checked against the graph's output lengths
  simcc_score: min          # mmpose / rtmlib: the smaller of the x and y maxima
  # mmpose's RTMPose data preprocessor: RGB, ImageNet mean/std (the defaults, written out).
  channel_order: rgb
  mean: [123.675, 116.28, 103.53]
  std: [58.395, 57.12, 57.375]
