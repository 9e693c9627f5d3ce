# The 2D source of each bout, per camera (independent of the camera set): imported keypoint JSON, or the synthetic
# ground truth through the noise model. Detection, tracking and 2D pose on the videos add a third rule here.


rule import_keypoints:
    input:
        keypoints=lambda wc: existing([BOUTS[wc.bout].keypoints[wc.camera]]),
        manifest="results/ingest/{bout}/manifest.json",
    output:
        keypoints="results/keypoints2d/{bout}/{camera}.parquet",
        feet="results/feet2d/{bout}/{camera}.parquet",  # the foot keypoints of the same rows (ground stage)
    wildcard_constraints:
        bout=_alternatives(bouts_with_source("keypoints")),
    params:
        source=lambda wc: BOUTS[wc.bout].keypoints[wc.camera],
        fmt=lambda wc: BOUTS[wc.bout].keypoints_format,
        offset=lambda wc: BOUTS[wc.bout].frame_offsets[wc.camera],
        code=script_code("../scripts/import_keypoints.py"),
    log:
        "logs/import_keypoints/{bout}/{camera}.log",
    benchmark:
        "benchmarks/import_keypoints/{bout}/{camera}.tsv"
    conda:
        "../../envs/conda/ringcap.yaml"
    script:
        "../scripts/import_keypoints.py"


rule keypoints_from_ground_truth:
    input:
        sources=bout_sources,
        manifest="results/ingest/{bout}/manifest.json",
    output:
        "results/keypoints2d/{bout}/{camera}.parquet",
    wildcard_constraints:
        bout=_alternatives(bouts_with_source("ground_truth")),
    params:
        ground_truth=lambda wc: BOUTS[wc.bout].ground_truth,
        settings=config["noise2d"],
        code=script_code("../scripts/keypoints_from_ground_truth.py"),
    log:
        "logs/keypoints_from_ground_truth/{bout}/{camera}.log",
    benchmark:
        "benchmarks/keypoints_from_ground_truth/{bout}/{camera}.tsv"
    conda:
        "../../envs/conda/ringcap.yaml"
    script:
        "../scripts/keypoints_from_ground_truth.py"
