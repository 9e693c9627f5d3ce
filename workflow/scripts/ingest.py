"""Adapter: probe a bout's videos and calibration, write its manifest and normalised calibration."""

import json

from ringcap.ingest import IngestSettings, ingest_bout
from ringcap.io.atomic import write_text
from ringcap.io.calibration import read_calibration, write_calibration
from ringcap.io.video import video_size
from ringcap.logs import job_logging

bout = snakemake.params.bout
with job_logging(snakemake.log[0], where=f"bout {bout.bout_id!r}"):
    fmt = None if bout.calibration_format == "auto" else bout.calibration_format
    sizes = {cam: video_size(path, cam) for cam, path in bout.videos.items()}  # for a calibration that has none
    rig = read_calibration(bout.calibration, fmt, image_size=sizes or None).subset(bout.cameras)
    manifest = ingest_bout(bout.bout_id, bout.cameras, bout.videos, rig, bout.fps, bout.frame_offsets,
                           IngestSettings.from_mapping(snakemake.params.settings))
    manifest.update(source2d=bout.source2d, n_boxers=bout.n_boxers, referees=bout.referees, ground_truth=bout.ground_truth,
                    calibration=bout.calibration, camera_sets=list(bout.camera_sets))
    write_calibration(rig, snakemake.output.calibration, "opencv_json")
    write_text(snakemake.output.manifest, json.dumps(manifest, indent=1))
