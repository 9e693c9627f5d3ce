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
from ringcap.triangulate.ring import RoleSettings, drop_outside, outside_ring, ring_centre
from ringcap.triangulate.roles import with_roles
from ringcap.triangulate.stage import TriangulationSettings, triangulate_bout

wc = snakemake.wildcards
with job_logging(snakemake.log[0], where=f"bout {wc.bout!r}, camera set {wc.camset!r}") as log:
    manifest = json.loads(open(snakemake.input.manifest, encoding="utf-8").read())
    full_rig = read_calibration(snakemake.input.calibration, "opencv_json")
    rig = full_rig.subset(snakemake.params.cameras)
    role_settings = parse_settings(RoleSettings, snakemake.params.roles, "roles")
    joints = triangulate_bout(read_camera_set(snakemake.input.keypoints), read_association(snakemake.input.association),
                              rig, parse_settings(TriangulationSettings, snakemake.params.settings, "triangulation"),
                              fps_hz=manifest["fps"], bout=wc.bout)
    # the ring from every camera of the bout, so that all camera sets drop the same people; the referee is chosen
    # among those inside it first
    centre = ring_centre(full_rig, role_settings)
    joints, roles = with_roles(joints, snakemake.params.n_boxers, snakemake.params.referees,
                               outside_ring(joints, centre, role_settings))
    log.info("roles: %s", {int(p): r for p, r in zip(joints.person_id, roles.roles)})
    roles_json = roles.to_json(joints.person_id)
    joints, ring = drop_outside(joints, centre, role_settings)
    for pid, entry in ring.items():
        roles_json[str(pid)].update(entry)
        if entry["dropped"]:
            log.info("person %d dropped: %s", pid, entry["dropped"])
    gt = read_ground_truth_joints(snakemake.params.ground_truth, roles=None) if snakemake.params.ground_truth else None
    write_table(joints.to_table(), snakemake.output.joints, kind="joints3d",
                extra={**joints.table_metadata(), "bout": wc.bout, "camset": wc.camset, "fps": manifest["fps"],
                       "config_hash": config_hash(snakemake.params.settings)})
    metrics = triangulation_metrics(joints, gt)
    metrics["roles"] = roles_json
    write_text(snakemake.output.metrics, json.dumps(metrics, indent=1))
