"""Adapter: track one camera set's SMPL fit with the physics humanoids; write motion, MJCF and metrics."""

import json
import os
import time

# Snakemake exports OMP/OPENBLAS_NUM_THREADS = the rule's threads, which the tracker already spends on one Python
# thread per person: BLAS threads on its small matrices would oversubscribe the cores (measured: 4.4x slower).
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

from ringcap.body import load_body_model  # noqa: E402
from ringcap.io.atomic import write_text  # noqa: E402
from ringcap.io.parquet import config_hash, write_table  # noqa: E402
from ringcap.logs import job_logging  # noqa: E402
from ringcap.physics import KIND, PhysicsSettings, build_bout_model, physics_metrics, to_table, track_bout  # noqa
from ringcap.physics.io import read_fit, read_ground_truth_smpl24  # noqa: E402
from ringcap.settings import parse_settings  # noqa: E402

wc = snakemake.wildcards
with job_logging(snakemake.log[0], where=f"bout {wc.bout!r}, camera set {wc.camset!r}") as log:
    start = time.perf_counter()
    settings = parse_settings(PhysicsSettings, snakemake.params.settings, "physics")
    manifest = json.loads(open(snakemake.input.manifest, encoding="utf-8").read())
    fit = read_fit(snakemake.input.fit)
    model = build_bout_model(load_body_model(snakemake.params.body_model), fit, settings)
    write_text(snakemake.output.mjcf, model.to_xml())
    result = track_bout(model, fit, manifest["fps"], settings, bout=wc.bout)
    write_table(to_table(result), snakemake.output.motion, kind=KIND,
                extra={"bout": wc.bout, "camset": wc.camset, "fps": manifest["fps"], "units": "m, rad, N, mm",
                       "config_hash": config_hash(settings)})
    gt = read_ground_truth_smpl24(snakemake.params.ground_truth, fit) if snakemake.params.ground_truth else None
    metrics = physics_metrics(result, model, fit, gt, settings.floor_z_m, time.perf_counter() - start)
    log.info("physics: %d frames, mpjpe_ref %.1f mm, falls %d", metrics["frames"], metrics["mpjpe_ref_mm"],
             metrics["falls"])
    write_text(snakemake.output.metrics, json.dumps(metrics, indent=1))
