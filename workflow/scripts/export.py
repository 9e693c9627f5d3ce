"""Adapter: one bout x camera set's USD / AMASS / TRC exports (the dataset tables: dataset_table.py)."""

import json
from pathlib import Path

from ringcap.body import load_body_model
from ringcap.export import (ExportSettings, export_bout, joint_tracks_from_joints3d, smpl_motions_from_physics,
                            smpl_motions_from_table)
from ringcap.export.motion import roles_from_joints3d
from ringcap.io import tables
from ringcap.io.calibration import read_calibration
from ringcap.io.floor import world_to_floor_of
from ringcap.logs import job_logging
from ringcap.settings import parse_settings

wc, inp, params = snakemake.wildcards, snakemake.input, snakemake.params
with job_logging(snakemake.log[0], where=f"bout {wc.bout!r}, camera set {wc.camset!r}"):
    settings = parse_settings(ExportSettings, params.settings, "export")
    fps = json.loads(Path(inp.manifest).read_text(encoding="utf-8"))["fps"]
    rig = read_calibration(inp.calibration, "opencv_json").subset(params.cameras)
    smpl_path, smpl_source = params.smpl.path, params.smpl.source
    smpl_kind = {"fit": "smpl_fit", "ground_truth": "gt_smpl"}.get(smpl_source)
    motions = smpl_motions_from_table(tables.read(smpl_path, smpl_kind)[0], where=smpl_path) if smpl_path else None
    joints_table = tables.read(inp.joints3d, "joints3d")[0]
    tracks = joint_tracks_from_joints3d(joints_table, where=inp.joints3d)
    roles = roles_from_joints3d(joints_table)  # person id -> boxer / referee, in export.json and the USD layer
    body = load_body_model(params.body_model, keypoint_regressor=params.keypoint_regressor)
    physics_table, physics_meta = tables.read(inp.physics[0], "physics") if inp.physics else (None, {})
    physics = (smpl_motions_from_physics(physics_table, motions, body, where=inp.physics[0])
               if physics_table is not None and motions else None)
    # The floor the physics ran on (the ground stage's, or the physics.floor_z_m override), where it ran.
    floor = physics_meta.get("floor_frame") or {}
    world_to_floor = (world_to_floor_of(floor, f"{inp.physics[0]} (floor_frame)") if "world_to_floor" in floor
                      else None)
    export_bout(snakemake.output.export, bout=wc.bout, camset=wc.camset, fps_hz=fps, joints=tracks, motions=motions,
                smpl_source=smpl_source or "none", body=body, rig=rig, settings=settings, physics_motions=physics,
                world_to_floor=world_to_floor, floor_source=floor.get("source"),
                metadata={"roles": roles} if roles else None)
