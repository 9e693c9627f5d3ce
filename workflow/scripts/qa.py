"""Adapter: assemble qa/metrics.json from the stages' metrics and benchmarks, and render the bout's QA page from
the stage tables it is given."""

import json
from pathlib import Path

from ringcap.io.atomic import write_text
from ringcap.io.floor import read_floor_plane
from ringcap.logs import job_logging
from ringcap.qa.data import QAInputs
from ringcap.qa.report import build_bout_qa
from ringcap.qa.settings import QASettings
from ringcap.settings import parse_settings

wc = snakemake.wildcards
with job_logging(snakemake.log[0], where=f"bout {wc.bout!r}, camera set {wc.camset!r}"):
    given = snakemake.input
    truth_2d = Path(snakemake.params.ground_truth or "/nonexistent") / "keypoints2d.parquet"  # synthetic bouts'
    keypoints = [given.keypoints] if isinstance(given.keypoints, str) else list(given.keypoints)  # one camera: a str
    inputs = QAInputs(manifest=given.manifest, calibration=given.calibration, keypoints=keypoints,
                      association=given.association or None, joints3d=given.joints3d or None,
                      cameras=tuple(snakemake.params.cameras), physics=given.physics_table or None,
                      fit=given.fit_table or None,
                      ground_truth_2d=truth_2d if truth_2d.is_file() else None, body_model=snakemake.params.body_model)
    metrics, page = build_bout_qa(
        bout=wc.bout,
        camset=wc.camset,
        manifest_path=snakemake.input.manifest,
        stage_metric_paths={stage: snakemake.input[stage] for stage in snakemake.params.stages},
        stage_benchmarks=snakemake.params.benchmarks,
        inputs=inputs,
        settings=parse_settings(QASettings, snakemake.params.settings, "qa"),
        ground_truth_dir=snakemake.params.ground_truth or None,
        floor=read_floor_plane(given.ground) if given.ground else None,
    )
    write_text(snakemake.output.metrics, json.dumps(metrics, indent=1))
    write_text(snakemake.output.page, page)
