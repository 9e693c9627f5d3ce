"""Adapter: one camera's detections simulated from a synthetic bout's true 2D keypoints (noise model)."""

import json
from pathlib import Path

from ringcap.io.ground_truth import KIND_KEYPOINTS2D, read_ground_truth
from ringcap.io.keypoints2d import write_keypoints2d
from ringcap.io.parquet import config_hash
from ringcap.logs import job_logging
from ringcap.settings import parse_settings
from ringcap.source2d import noisy_keypoints_from_ground_truth, stable_seed
from ringcap.triangulate.noise import NoiseSettings

wc = snakemake.wildcards
with job_logging(snakemake.log[0], where=f"bout {wc.bout!r}, camera {wc.camera!r}"):
    # everyone in view, as a detector sees them: boxers, the referee and the people outside the ropes
    table = read_ground_truth(Path(snakemake.params.ground_truth) / "keypoints2d.parquet", KIND_KEYPOINTS2D,
                              roles=None)
    kp = noisy_keypoints_from_ground_truth(table, wc.camera, parse_settings(NoiseSettings, snakemake.params.settings,
                                                                            "noise2d"), stable_seed(wc.bout, wc.camera))
    fps = json.loads(open(snakemake.input.manifest, encoding="utf-8").read())["fps"]
    write_keypoints2d(kp, snakemake.output[0], {"bout": wc.bout, "camera": wc.camera, "source": "ground_truth+noise",
                                                "fps": fps, "config_hash": config_hash(snakemake.params.settings)})
