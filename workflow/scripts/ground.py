"""Adapter: the floor of one bout x camera set (the sheet's, else from the triangulated feet: their foot keypoints
where the bout's 2D source carries them, else the ankles) -> ground json."""

import json

from ringcap.associate.result import read_association
from ringcap.body import load_body_model
from ringcap.ground import GroundSettings, body_foot_reference, estimate_ground, parse_floor, read_joints3d
from ringcap.ground.feet3d import triangulate_feet
from ringcap.io.atomic import write_text
from ringcap.io.calibration import read_calibration
from ringcap.io.feet2d import read_camera_set_feet
from ringcap.logs import job_logging
from ringcap.settings import parse_settings
from ringcap.triangulate.stage import TriangulationSettings

wc = snakemake.wildcards
with job_logging(snakemake.log[0], where=f"bout {wc.bout!r}, camera set {wc.camset!r}") as log:
    settings = parse_settings(GroundSettings, snakemake.params.settings, "ground")
    manifest = json.loads(open(snakemake.input.manifest, encoding="utf-8").read())
    frames, persons, points, usable, views = read_joints3d(snakemake.input.joints3d)
    feet = None
    if "feet" in snakemake.input.keys() and settings.foot_keypoints:
        foot_rows = read_camera_set_feet(snakemake.input.feet)
        if foot_rows.any_present:
            tri = parse_settings(TriangulationSettings, snakemake.params.triangulation, "triangulation")
            rig = read_calibration(snakemake.input.calibration, "opencv_json").subset(snakemake.params.cameras)
            feet = triangulate_feet(foot_rows, read_association(snakemake.input.association), rig, frames, persons,
                                    min_confidence=tri.min_confidence, threshold_px=tri.reject_threshold_px,
                                    per_joint=tri.weighting == "joint", bout=wc.bout)
    sheet = snakemake.params.floor
    floor = parse_floor(sheet, f"bout {wc.bout!r}, sheet column 'floor'") if sheet else None
    body = load_body_model(snakemake.params.body_model, keypoint_regressor=snakemake.params.keypoint_regressor)
    ground = estimate_ground(points, usable, views, persons, manifest["fps"], settings,
                             body_foot_reference(body), floor,
                             bout=wc.bout, camset=wc.camset, feet=feet)
    log.info("ground (%s, soles from %s): normal %s, offset %.3f m, tilt %.1f deg, inliers %s, residual %s mm, "
             "inconsistent %s", ground.source, ground.sole_source, ground.normal.round(4).tolist(), ground.offset_m,
             ground.tilt_deg, ground.inlier_fraction, ground.residual_mm, ground.inconsistent_persons)
    for warning in ground.warnings:
        log.warning("%s", warning)
    write_text(snakemake.output.ground, json.dumps(ground.to_json(), indent=1))
