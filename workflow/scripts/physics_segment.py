"""Adapter: track one segment of a camera set's joined SMPL fit with the physics humanoids (from the fit at the
segment's first context frame); write its result for the join."""

import json
import os
import time

# Snakemake exports OMP/OPENBLAS_NUM_THREADS = the rule's threads, which the tracker already spends on one process
# (or thread) per person: BLAS threads on its small matrices would oversubscribe the cores (measured: 4.4x slower).
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

from ringcap.body import load_body_model  # noqa: E402
from ringcap.logs import job_logging  # noqa: E402
from ringcap.physics import PhysicsSettings, build_bout_model, track_bout  # noqa: E402
from ringcap.physics.io import read_fit, write_segment_result  # noqa: E402
from ringcap.physics.join import slice_sequence  # noqa: E402
from ringcap.physics.simulation_frame import simulation_frame  # noqa: E402
from ringcap.segments import SegmentPlan  # noqa: E402
from ringcap.settings import parse_settings  # noqa: E402

wc = snakemake.wildcards
with job_logging(snakemake.log[0], where=f"bout {wc.bout!r}, camera set {wc.camset!r}, segment {wc.segment}"):
    start = time.perf_counter()
    settings = parse_settings(PhysicsSettings, snakemake.params.settings, "physics")
    manifest = json.loads(open(snakemake.input.manifest, encoding="utf-8").read())
    plan = SegmentPlan.from_json(json.loads(open(snakemake.input.plan, encoding="utf-8").read()), snakemake.input.plan)
    ground = json.loads(open(snakemake.input.ground, encoding="utf-8").read())
    fit = read_fit(snakemake.input.fit)
    model = build_bout_model(load_body_model(snakemake.params.body_model,
                                             keypoint_regressor=snakemake.params.keypoint_regressor), fit, settings)
    part = slice_sequence(fit, plan.segments[int(wc.segment)], bout=wc.bout)
    result = track_bout(model, part, manifest["fps"], settings, bout=wc.bout,
                        world_to_floor=simulation_frame(ground, snakemake.input.ground, settings), segment=True)
    result.timings_s["wall_s"] = time.perf_counter() - start  # the join adds it to the stage's seconds
    write_segment_result(snakemake.output.result, result)
