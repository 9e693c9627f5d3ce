"""Adapter: cut one camera set's triangulated frames into the time segments the fit and physics run as jobs."""

import json

import pyarrow.parquet as pq

from ringcap.errors import StageError
from ringcap.io.atomic import write_text
from ringcap.logs import job_logging
from ringcap.segments import SegmentSettings, plan_segments
from ringcap.settings import parse_settings

wc = snakemake.wildcards
with job_logging(snakemake.log[0], where=f"bout {wc.bout!r}, camera set {wc.camset!r}") as log:
    settings = parse_settings(SegmentSettings, snakemake.params.settings, "segments")
    fps = json.loads(open(snakemake.input.manifest, encoding="utf-8").read())["fps"]
    frames = pq.read_table(snakemake.input.joints3d, columns=["frame"])["frame"].to_numpy()
    if frames.size == 0:
        raise StageError(f"{snakemake.input.joints3d}: the triangulation has no rows", bout=wc.bout)
    plan = plan_segments(int(frames.min()), int(frames.max() - frames.min() + 1), fps, settings)
    log.info("segments: %d frames at %g fps -> %d segment(s)", plan.n_frames, fps, len(plan))
    write_text(snakemake.output.plan, json.dumps(plan.to_json(), indent=1))
