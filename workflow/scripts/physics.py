"""Adapter: join one camera set's physics segments into the bout's motion; write motion, MJCF and metrics."""

import json
import os
import time

# Snakemake exports OMP/OPENBLAS_NUM_THREADS = the rule's threads: BLAS threads on the small matrices of the
# forward kinematics and metrics would oversubscribe the cores (the tracker itself runs in physics_segment.py).
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

from ringcap.body import load_body_model  # noqa: E402
from ringcap.io.atomic import write_text  # noqa: E402
from ringcap.io.parquet import config_hash, write_table  # noqa: E402
from ringcap.io.tables import with_role_column  # noqa: E402
from ringcap.logs import job_logging  # noqa: E402
from ringcap.physics import KIND, PhysicsSettings, build_bout_model, physics_metrics, to_table  # noqa: E402
from ringcap.physics.io import read_fit, read_fit_roles, read_ground_truth_smpl24, read_segment_result  # noqa: E402
from ringcap.physics.join import join_results  # noqa: E402
from ringcap.physics.simulation_frame import simulation_frame  # noqa: E402
from ringcap.segments import SegmentPlan  # noqa: E402
from ringcap.settings import parse_settings  # noqa: E402

wc = snakemake.wildcards
with job_logging(snakemake.log[0], where=f"bout {wc.bout!r}, camera set {wc.camset!r}") as log:
    start = time.perf_counter()
    settings = parse_settings(PhysicsSettings, snakemake.params.settings, "physics")
    manifest = json.loads(open(snakemake.input.manifest, encoding="utf-8").read())
    plan = SegmentPlan.from_json(json.loads(open(snakemake.input.plan, encoding="utf-8").read()), snakemake.input.plan)
    ground = json.loads(open(snakemake.input.ground, encoding="utf-8").read())
    world_to_floor = simulation_frame(ground, snakemake.input.ground, settings)
    fit = read_fit(snakemake.input.fit)
    model = build_bout_model(load_body_model(snakemake.params.body_model,
                                             keypoint_regressor=snakemake.params.keypoint_regressor), fit, settings)
    write_text(snakemake.output.mjcf, model.to_xml())  # the humanoids of the floor frame (floor z = 0)
    pieces = [read_segment_result(path) for path in snakemake.input.segments]
    result = join_results(pieces, plan, model, fit, world_to_floor, bout=wc.bout)
    floor = {"source": "physics.floor_z_m" if settings.floor_z_m is not None else ground["source"],
             "world_to_floor": world_to_floor.tolist(), "ground_json": snakemake.input.ground}
    # every person of the fit is simulated as a humanoid, the referee too; the table carries the fit's roles
    motion = with_role_column(to_table(result), read_fit_roles(snakemake.input.fit))
    write_table(motion, snakemake.output.motion, kind=KIND,
                extra={"bout": wc.bout, "camset": wc.camset, "fps": manifest["fps"], "units": "m, rad, N, mm",
                       "config_hash": config_hash(settings), "frame": "world (the calibration's)",
                       "floor_frame": floor, "segments": len(plan)})
    truth = read_ground_truth_smpl24(snakemake.params.ground_truth, fit) if snakemake.params.ground_truth else None
    gt, gt_roles = truth if truth is not None else (None, None)
    segments_wall_s = result.timings_s.pop("wall_s", 0.0)  # the segment jobs' own wall time, summed
    metrics = physics_metrics(result, model, fit, gt, segments_wall_s + time.perf_counter() - start, gt_roles)
    metrics["segments"] = {"count": len(plan), "overlap_frames": plan.overlap_frames}
    metrics["floor"] = {**floor, **{key: ground.get(key) for key in (
        "normal", "offset_m", "tilt_deg", "inlier_fraction", "residual_mm", "inconsistent_persons", "warnings")}}
    for pid, feet in ground.get("persons", {}).items():  # the ground stage's verdict on each person's feet
        if pid in metrics["per_person"]:
            metrics["per_person"][pid]["ground_foot_height_median_mm"] = feet["foot_height_median_mm"]
            metrics["per_person"][pid]["feet_consistent_with_floor"] = feet["consistent"]
    log.info("physics: %d frames in %d segment(s), mpjpe_ref %.1f mm, falls %d; per person %s", metrics["frames"],
             len(plan), metrics["mpjpe_ref_mm"], metrics["falls"],
             {p: (v["mpjpe_ref_mm"], v["reference_correction_mm"]) for p, v in metrics["per_person"].items()})
    write_text(snakemake.output.metrics, json.dumps(metrics, indent=1))
