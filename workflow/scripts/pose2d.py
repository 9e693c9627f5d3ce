"""Adapter: top-down 2D pose on one camera's tracked boxes; write its keypoints2d table and the camera's metrics."""

import json
from pathlib import Path

from ringcap.io.atomic import write_text
from ringcap.io.ground_truth import IN_RING, KIND_KEYPOINTS2D, read_ground_truth
from ringcap.io.keypoints2d import write_keypoints2d
from ringcap.io.parquet import config_hash
from ringcap.logs import job_logging
from ringcap.io.keypoint_json import import_camera_keypoints
from ringcap.pose2d import PoseSettings, pose_camera, pose_metrics, reference_metrics
from ringcap.settings import parse_settings
from ringcap.track import read_tracks

wc = snakemake.wildcards
with job_logging(snakemake.log[0], where=f"bout {wc.bout!r}, camera {wc.camera!r}"):
    manifest = json.loads(Path(snakemake.input.manifest).read_text(encoding="utf-8"))
    cam = manifest["cameras"][wc.camera]
    settings = parse_settings(PoseSettings, snakemake.params.settings, "pose2d")
    tracks, meta = read_tracks(snakemake.input.tracks)
    kp = pose_camera(cam["video"], tracks, settings, frame_offset=cam["offset_frames"], n_frames=cam["frames"],
                     bout=wc.bout)
    write_keypoints2d(kp, snakemake.output.keypoints, {"bout": wc.bout, "camera": wc.camera, "fps": manifest["fps"],
                                                       "source": "video", "pose_model": settings.model,
                                                       "config_hash": config_hash(snakemake.params.settings)})
    gt = snakemake.params.ground_truth
    # the persons in the ring (boxers and referee) are the ones the tracker gives ids to
    truth = read_ground_truth(Path(gt) / "keypoints2d.parquet", KIND_KEYPOINTS2D, roles=IN_RING) if gt else None
    metrics = pose_metrics(kp, truth, wc.camera, frame_offset=cam["offset_frames"])
    reference, reference_format = snakemake.params.reference
    if reference and reference_format:
        metrics.update(reference_metrics(kp, import_camera_keypoints(reference, reference_format, wc.camera,
                                                                     cam["offset_frames"])))
    write_text(snakemake.output.metrics, json.dumps(metrics, indent=1))
