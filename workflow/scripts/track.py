"""Adapter: detect and track the persons of one camera's video; write the tracks and the camera's metrics."""

import json
from pathlib import Path

from ringcap.io.atomic import write_text
from ringcap.io.calibration import read_calibration
from ringcap.io.ground_truth import IN_RING, KIND_KEYPOINTS2D, read_ground_truth
from ringcap.io.parquet import config_hash, write_table
from ringcap.logs import job_logging
from ringcap.settings import parse_settings
from ringcap.track import TrackStageSettings, track_camera, track_metrics
from ringcap.track.ring_gate import ring_gate
from ringcap.track.table import KIND
from ringcap.triangulate.ring import RoleSettings

wc = snakemake.wildcards
with job_logging(snakemake.log[0], where=f"bout {wc.bout!r}, camera {wc.camera!r}"):
    manifest = json.loads(Path(snakemake.input.manifest).read_text(encoding="utf-8"))
    cam = manifest["cameras"][wc.camera]
    settings = parse_settings(TrackStageSettings, snakemake.params.settings, "tracking")
    gate = ring_gate(read_calibration(snakemake.input.calibration, "opencv_json"), wc.camera,
                     parse_settings(RoleSettings, snakemake.params.roles, "roles"), settings.ring_gate)
    tracks, info = track_camera(cam["video"], wc.camera, settings, frame_offset=cam["offset_frames"],
                                n_frames=cam["frames"], n_persons=snakemake.params.n_in_ring, bout=wc.bout,
                                fps=manifest["fps"], ring=gate)
    write_table(tracks.to_table(), snakemake.output.tracks, kind=KIND, extra={
        "bout": wc.bout, "camera": wc.camera, "fps": manifest["fps"], "frame_offset": cam["offset_frames"],
        "n_frames": info["n_frames"], "bad_frames": info["bad_frames"], "detector": settings.detector.model,
        "config_hash": config_hash(snakemake.params.settings)})
    gt = snakemake.params.ground_truth
    # the persons in the ring (boxers and referee) are the ones the tracker gives ids to; their role column scores
    # each role apart (per_role, role_confusion_frac)
    truth = read_ground_truth(Path(gt) / "keypoints2d.parquet", KIND_KEYPOINTS2D, roles=IN_RING) if gt else None
    metrics = track_metrics(tracks, truth, manifest["fps"], info["n_frames"])
    metrics.update(bad_frames=len(info["bad_frames"]), outside_ring_tracks=info["outside_ring_tracks"],
                   longest_empty_s=max((b - a + 1 for a, b in info["empty_spans"]), default=0) / manifest["fps"])
    write_text(snakemake.output.metrics, json.dumps(metrics, indent=1))
