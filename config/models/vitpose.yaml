# 2D pose: a ViTPose or HRNet top-down heatmap model exported to ONNX (mmpose's tools/deployment or mmdeploy;
# ViTPose's own export): input (B, 3, 256, 192), one output (B, 17, 64, 48) heatmaps, decoded with DARK.
# Use with: snakemake --cores all --configfile config/models/vitpose.yaml (merged over config/config.yaml; give a
# detector and a pose file together to change both).
# ringcap does not ship or download these weights: set `model` to your file.
pose2d:
  model: models/vitpose-b-coco-256x192.onnx
  family: heatmap
  input_hw: [256, 192]      # h x w, read from the graph when static
  padding: 1.25
  decode: dark
  blur_kernel: 11           # DARK's blur for heatmaps trained with sigma 2
  flip_test: false          # true averages with the flipped crop (twice the cost)
  flip_shift: true          # ViTPose's classic (non-UDP) head
  channel_order: rgb
  mean: [123.675, 116.28, 103.53]
  std: [58.395, 57.12, 57.375]
