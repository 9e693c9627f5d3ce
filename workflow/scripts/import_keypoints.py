"""Adapter: one camera's imported 2D keypoint JSON -> the keypoints Parquet on the bout's timeline, and its foot
keypoints (same rows; all missing where the format has no feet) for the ground stage."""

import json

from ringcap.io.feet2d import write_feet2d
from ringcap.io.keypoint_json import import_camera_keypoints_with_feet
from ringcap.io.keypoints2d import write_keypoints2d
from ringcap.io.parquet import config_hash
from ringcap.logs import job_logging

wc = snakemake.wildcards
with job_logging(snakemake.log[0], where=f"bout {wc.bout!r}, camera {wc.camera!r}") as log:
    kp, feet = import_camera_keypoints_with_feet(snakemake.params.source, snakemake.params.fmt, wc.camera,
                                                 snakemake.params.offset)
    fps = json.loads(open(snakemake.input.manifest, encoding="utf-8").read())["fps"]
    settings = {"keypoints_format": snakemake.params.fmt, "frame_offset": snakemake.params.offset}
    meta = {"bout": wc.bout, "camera": wc.camera, "source": "imported", "fps": fps, "config_hash": config_hash(settings)}
    log.info("%d detections, %s foot keypoints", len(kp), "with" if feet.any_present else "without")
    write_keypoints2d(kp, snakemake.output.keypoints, meta)
    write_feet2d(feet, snakemake.output.feet, meta)
