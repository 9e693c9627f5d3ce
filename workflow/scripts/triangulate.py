"""Adapter: triangulate one camera set's associated 2D keypoints; write the joints and the stage's metrics."""

import json

from ringcap.associate import read_association
from ringcap.io.atomic import write_text
from ringcap.io.calibration import read_calibration
from ringcap.io.keypoints2d import read_camera_set
from ringcap.io.parquet import config_hash, write_table
from ringcap.logs import job_logging
from ringcap.settings import parse_settings
from ringcap.triangulate.metrics import read_ground_truth_joints, triangulation_metrics
from ringcap.triangulate.roles import with_roles
from ringcap.triangulate.stage import TriangulationSettings, triangulate_bout

wc = snakemake.wildcards
with job_logging(snakemake.log[0], where=f"bout {wc.bout!r}, camera set {wc.camset!r}") as log:
    manifest = json.loads(open(snakemake.input.manifest, encoding="utf-8").read())
    rig = read_calibration(snakemake.input.calibration, "opencv_json").subset(snakemake.params.cameras)
    joints = triangulate_bout(read_camera_set(snakemake.input.keypoints), read_association(snakemake.input.association),
                              rig, parse_settings(TriangulationSettings, snakemake.params.settings, "triangulation"),
                              fps_hz=manifest["fps"], bout=wc.bout)
    joints, roles = with_roles(joints, snakemake.params.n_boxers, snakemake.params.referees)
    log.info("roles: %s", {int(p): r for p, r in zip(joints.person_id, roles.roles)})
    gt = read_ground_truth_joints(snakemake.params.ground_truth, roles=None) if snakemake.params.ground_truth else None
    write_table(joints.to_table(), snakemake.output.joints, kind="joints3d",
                extra={**joints.table_metadata(), "bout": wc.bout, "camset": wc.camset, "fps": manifest["fps"],
                       "config_hash": config_hash(snakemake.params.settings)})
    metrics = triangulation_metrics(joints, gt)
    metrics["roles"] = roles.to_json(joints.person_id)
    write_text(snakemake.output.metrics, json.dumps(metrics, indent=1))
