"""Adapter: the floor of one bout x camera set (the sheet's, else from the triangulated feet) -> ground json."""

import json

from ringcap.body import load_body_model
from ringcap.ground import GroundSettings, body_foot_reference, estimate_ground, parse_floor, read_joints3d
from ringcap.io.atomic import write_text
from ringcap.logs import job_logging
from ringcap.settings import parse_settings

wc = snakemake.wildcards
with job_logging(snakemake.log[0], where=f"bout {wc.bout!r}, camera set {wc.camset!r}") as log:
    settings = parse_settings(GroundSettings, snakemake.params.settings, "ground")
    manifest = json.loads(open(snakemake.input.manifest, encoding="utf-8").read())
    frames, persons, points, usable, views = read_joints3d(snakemake.input.joints3d)
    sheet = snakemake.params.floor
    floor = parse_floor(sheet, f"bout {wc.bout!r}, sheet column 'floor'") if sheet else None
    ground = estimate_ground(points, usable, views, persons, manifest["fps"], settings,
                             body_foot_reference(load_body_model(snakemake.params.body_model)), floor,
                             bout=wc.bout, camset=wc.camset)
    log.info("ground (%s): normal %s, offset %.3f m, tilt %.1f deg, inliers %s, residual %s mm, inconsistent %s",
             ground.source, ground.normal.round(4).tolist(), ground.offset_m, ground.tilt_deg,
             ground.inlier_fraction, ground.residual_mm, ground.inconsistent_persons)
    for warning in ground.warnings:
        log.warning("%s", warning)
    write_text(snakemake.output.ground, json.dumps(ground.to_json(), indent=1))
