"""Adapter: the fit's pose pass over one segment's context frames, with the bout's betas held."""

import json

from ringcap.associate import read_association
from ringcap.body import load_body_model
from ringcap.fit import FitSettings, SMPLFit, load_priors
from ringcap.fit.inputs import read_joints3d
from ringcap.fit.join import segment_metadata, shape_from_json
from ringcap.fit.stage import fit_poses
from ringcap.io.calibration import read_calibration
from ringcap.io.keypoints2d import read_camera_set
from ringcap.io.parquet import write_table
from ringcap.logs import job_logging
from ringcap.segments import SegmentPlan
from ringcap.settings import parse_settings

wc = snakemake.wildcards
with job_logging(snakemake.log[0], where=f"bout {wc.bout!r}, camera set {wc.camset!r}, segment {wc.segment}"):
    settings = parse_settings(FitSettings, snakemake.params.settings, "fit")
    manifest = json.loads(open(snakemake.input.manifest, encoding="utf-8").read())
    plan = SegmentPlan.from_json(json.loads(open(snakemake.input.plan, encoding="utf-8").read()), snakemake.input.plan)
    segment = plan.segments[int(wc.segment)]
    shape = shape_from_json(json.loads(open(snakemake.input.shape, encoding="utf-8").read()), snakemake.input.shape)
    rig = read_calibration(snakemake.input.calibration, "opencv_json").subset(snakemake.params.cameras)
    body = load_body_model(settings.body_model_path, settings.gender, settings.keypoint_regressor_path)
    fit = fit_poses(read_joints3d(snakemake.input.joints3d), read_camera_set(snakemake.input.keypoints),
                    read_association(snakemake.input.association), rig, body,
                    load_priors(settings.gmm_path, settings.vposer_path), settings, manifest["fps"], shape,
                    (segment.context_start, segment.context_stop), bout=wc.bout)
    write_table(fit.to_table(), snakemake.output.fit, kind="smpl_fit",
                extra={**SMPLFit.table_metadata(body.name), **segment_metadata(fit), "bout": wc.bout,
                       "camset": wc.camset, "segment": segment.index, "fps": manifest["fps"]})
