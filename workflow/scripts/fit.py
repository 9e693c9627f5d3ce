"""Adapter: join one camera set's segment fits into the bout's fit; write it and its metrics."""

import json
from dataclasses import replace
from pathlib import Path

from ringcap.associate import read_association
from ringcap.body import load_body_model
from ringcap.fit import FitSettings, SMPLFit, fit_diagnostics, fit_metrics
from ringcap.fit.inputs import read_joints3d
from ringcap.fit.join import join_fits, read_segment_fit, shape_from_json
from ringcap.io import ground_truth as gt
from ringcap.io.atomic import write_text
from ringcap.io.calibration import read_calibration
from ringcap.io.keypoints2d import read_camera_set
from ringcap.io.parquet import config_hash, write_table
from ringcap.logs import job_logging
from ringcap.segments import SegmentPlan
from ringcap.settings import parse_settings

wc = snakemake.wildcards
with job_logging(snakemake.log[0], where=f"bout {wc.bout!r}, camera set {wc.camset!r}"):
    settings = parse_settings(FitSettings, snakemake.params.settings, "fit")
    manifest = json.loads(open(snakemake.input.manifest, encoding="utf-8").read())
    plan = SegmentPlan.from_json(json.loads(open(snakemake.input.plan, encoding="utf-8").read()), snakemake.input.plan)
    shape = shape_from_json(json.loads(open(snakemake.input.shape, encoding="utf-8").read()), snakemake.input.shape)
    rig = read_calibration(snakemake.input.calibration, "opencv_json").subset(snakemake.params.cameras)
    body = load_body_model(settings.body_model_path, settings.gender, settings.keypoint_regressor_path)
    pieces = [read_segment_fit(path, bout=wc.bout) for path in snakemake.input.segments]
    fit = join_fits(pieces, plan, shape, body, settings, bout=wc.bout)
    joints = read_joints3d(snakemake.input.joints3d)
    if joints.role is not None:  # the triangulation's roles travel with the persons
        role_of = dict(zip(joints.person_id.tolist(), joints.role))
        fit = replace(fit, role=tuple(role_of[int(p)] for p in fit.person_id))
    write_table(fit.to_table(), snakemake.output.fit, kind="smpl_fit",
                extra={**SMPLFit.table_metadata(body.name), "bout": wc.bout, "camset": wc.camset,
                       "cameras": list(rig.names), "fps": manifest["fps"], "segments": len(plan),
                       "config_hash": config_hash(snakemake.params.settings)})
    keypoints, association = read_camera_set(snakemake.input.keypoints), read_association(snakemake.input.association)
    truth = Path(snakemake.params.ground_truth) if snakemake.params.ground_truth else None
    # the boxers and the referee (scored per role), not the people outside the ropes
    tables = ((gt.read_ground_truth(truth / "smpl.parquet", gt.KIND_SMPL, roles=gt.IN_RING),
               gt.read_ground_truth(truth / "joints3d.parquet", gt.KIND_JOINTS3D, roles=gt.IN_RING))
              if truth else (None, None))
    metrics = {**fit_metrics(fit, *tables, body, joints, fps_hz=manifest["fps"]),
               **fit_diagnostics(fit, joints, keypoints, association, rig, settings, bout=wc.bout),
               "segments": {"count": len(plan), "overlap_frames": plan.overlap_frames}}
    write_text(snakemake.output.metrics, json.dumps(metrics, indent=1))
