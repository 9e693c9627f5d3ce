"""Top-down 2D pose with ONNX heatmap (ViTPose, HRNet) or SimCC (RTMPose) models (:mod:`ringcap.pose2d.estimator`);
door :func:`pose_camera`."""

from ringcap.pose2d.estimator import PoseEstimator, PoseSettings
from ringcap.pose2d.stage import pose_camera, pose_frames, pose_metrics, reference_metrics

__all__ = ["PoseEstimator", "PoseSettings", "pose_camera", "pose_frames", "pose_metrics", "reference_metrics"]
